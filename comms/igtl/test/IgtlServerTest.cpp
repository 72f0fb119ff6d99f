// The OpenIGTLink server against our own client (libopenigtlink's decoder): what each pose sends,
// its time stamps, the model on connect, several clients, clients that stop reading or misbehave,
// and no allocation per pose.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>

#include "AllocationCounter.hpp"
#include "IgtlTestClient.hpp"
#include "nasion/comms/igtl/IgtlServer.hpp"

namespace nasion::comms {
namespace {

using test::Received;
using test::TestClient;

constexpr std::int64_t kWall0 = 1'797'000'000'123'456'789;  // Dec 2026, ns
// The header's 32-bit binary fraction and libopenigtlink's conversions to and from ns lose a few
// ns.
constexpr std::int64_t kStampToleranceNs = 10;

IgtlConfig loopback() {
  IgtlConfig c;
  c.port = 0;
  c.bindAddress = "127.0.0.1";
  return c;
}

std::unique_ptr<IgtlServer> makeServer(const IgtlConfig& c = loopback()) {
  auto s = IgtlServer::create(c);
  EXPECT_TRUE(s.ok()) << s.error().message;
  return s.ok() ? std::move(s.value()) : nullptr;
}

IgtlModel model() {
  IgtlModel m;
  m.points = {{"nasion", core::Vec3(0, 0, 0)},
              {"lpa", core::Vec3(-75, -20, -30)},
              {"rpa", core::Vec3(75, -20, -30)},
              {"Cz", core::Vec3(0, -10, 120)}};
  m.vertices = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {0, 0, 10}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

IgtlPose pose(int i, bool valid = true) {
  IgtlPose p;
  p.wallNs = kWall0 + i * 33'333'333LL;
  p.ref_T_head =
      core::Se3(core::Quat(Eigen::AngleAxisd(0.01 * i, core::Vec3(0.3, 0.8, 0.5).normalized())),
                core::Vec3(10.0 + i, -20.5, 600.25));
  p.valid = valid;
  std::snprintf(p.status, sizeof p.status, "%s", valid ? "TRACKING" : "LOST");
  std::snprintf(p.state, sizeof p.state, "%s", valid ? "TRACKING" : "LOST");
  std::snprintf(p.reason, sizeof p.reason, "%s", valid ? "" : "no face");
  return p;
}

// Polls the server and reads the clients until done() or 2 s.
bool pump(IgtlServer& s, std::initializer_list<TestClient*> clients,
          const std::function<bool()>& done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (std::chrono::steady_clock::now() < end) {
    s.poll(1);
    for (TestClient* c : clients) (void)c->read();
    if (done()) return true;
  }
  return false;
}

std::size_t count(const TestClient& c, const std::string& type) {
  std::size_t n = 0;
  for (const Received& r : c.messages) n += r.type == type ? 1 : 0;
  return n;
}

void expectTransform(const Received& r, const core::Se3& T, std::int64_t wallNs) {
  EXPECT_EQ(r.type, "TRANSFORM");
  EXPECT_TRUE(r.crcOk);
  EXPECT_LE(std::llabs(r.stampNs - wallNs), kStampToleranceNs)
      << "stamp " << r.stampNs << " vs " << wallNs;
  const core::Mat3 R = T.rotationMatrix();
  for (int c = 0; c < 3; ++c) {
    for (int row = 0; row < 3; ++row)
      EXPECT_NEAR(r.matrix[static_cast<std::size_t>(c * 3 + row)], R(row, c), 1e-6);
    EXPECT_NEAR(r.matrix[static_cast<std::size_t>(9 + c)], T.translation()[c], 1e-4);
  }
}

TEST(IgtlServer, ModelOnConnectThenTransformsInOrderWithCaptureTimes) {
  auto s = makeServer();
  ASSERT_TRUE(s);
  ASSERT_TRUE(s->setModel(model(), kWall0).ok());
  TestClient c(s->port());
  ASSERT_TRUE(c.connected());
  ASSERT_TRUE(pump(*s, {&c}, [&] { return c.messages.size() >= 2; }));
  ASSERT_EQ(c.messages[0].type, "POINT");
  ASSERT_EQ(c.messages[1].type, "POLYDATA");
  for (int i = 0; i < 50; ++i) s->send(pose(i));
  ASSERT_TRUE(pump(*s, {&c}, [&] { return c.messages.size() >= 52; }));
  for (int i = 0; i < 50; ++i) {
    const Received& r = c.messages[static_cast<std::size_t>(2 + i)];
    EXPECT_EQ(r.device, "HeadToReference");
    expectTransform(r, pose(i).ref_T_head, pose(i).wallNs);
  }
  EXPECT_EQ(s->counters().transforms, 50u);
  EXPECT_EQ(s->counters().statuses, 0u);
}

TEST(IgtlServer, PointAndPolydataCarryTheModel) {
  auto s = makeServer();
  ASSERT_TRUE(s);
  ASSERT_TRUE(s->setModel(model(), kWall0).ok());
  TestClient c(s->port());
  ASSERT_TRUE(pump(*s, {&c}, [&] { return c.messages.size() >= 2; }));
  const Received& p = c.messages[0];
  EXPECT_TRUE(p.crcOk);
  EXPECT_EQ(p.device, "HeadModelPoints");
  const IgtlModel m = model();
  ASSERT_EQ(p.pointNames.size(), m.points.size());
  for (std::size_t i = 0; i < m.points.size(); ++i) {
    EXPECT_EQ(p.pointNames[i], m.points[i].name);
    for (int k = 0; k < 3; ++k)
      EXPECT_FLOAT_EQ(p.points[i][static_cast<std::size_t>(k)],
                      static_cast<float>(m.points[i].pMm[k]));
  }
  const Received& d = c.messages[1];
  EXPECT_TRUE(d.crcOk);
  EXPECT_EQ(d.device, "HeadModelSurface");
  EXPECT_EQ(d.vertices, 4);
  EXPECT_EQ(d.polygons, 2);
  EXPECT_EQ(d.firstPolygon, (std::array<unsigned, 3>{0, 1, 2}));
  // Asked again (GET_POINT), it comes again.
  igtl::GetPointMessage::Pointer get = igtl::GetPointMessage::New();
  get->SetDeviceName("HeadModelPoints");
  get->Pack();
  ASSERT_TRUE(c.sendBytes(get->GetPackPointer(), static_cast<std::size_t>(get->GetPackSize())));
  ASSERT_TRUE(pump(*s, {&c}, [&] { return c.messages.size() >= 4; }));
  EXPECT_EQ(c.messages[2].type, "POINT");
  EXPECT_EQ(s->counters().received, 1u);
}

TEST(IgtlServer, InvalidPoseSendsStatusWithReasonAndNoTransform) {
  auto s = makeServer();
  ASSERT_TRUE(s);
  TestClient c(s->port());
  ASSERT_TRUE(pump(*s, {&c}, [&] { return s->clients() == 1; }));
  IgtlPose first = pose(0);
  first.stateChanged = true;
  first.stateCode = 3;
  s->send(first);  // STATUS OK (state change) + TRANSFORM
  s->send(pose(1, false));
  s->send(pose(2, false));
  ASSERT_TRUE(pump(*s, {&c}, [&] { return c.messages.size() >= 4; }));
  ASSERT_EQ(c.messages.size(), 4u);
  EXPECT_EQ(c.messages[0].type, "STATUS");
  EXPECT_EQ(c.messages[0].code, 1);  // OK
  EXPECT_EQ(c.messages[0].subcode, 3);
  EXPECT_EQ(c.messages[1].type, "TRANSFORM");
  for (std::size_t i : {2u, 3u}) {
    const Received& r = c.messages[i];
    EXPECT_TRUE(r.crcOk);
    EXPECT_EQ(r.type, "STATUS");
    EXPECT_EQ(r.device, "HeadToReference");
    EXPECT_EQ(r.code, 13);  // NOT_READY
    EXPECT_EQ(r.errorName, "LOST");
    EXPECT_NE(r.text.find("no face"), std::string::npos) << r.text;
    EXPECT_LE(std::llabs(r.stampNs - pose(static_cast<int>(i) - 1).wallNs), kStampToleranceNs);
  }
}

TEST(IgtlServer, TargetsAreSentAsTransformsOfTheirPointInReference) {
  IgtlConfig cfg = loopback();
  cfg.targets = {{"C3", core::Vec3(-60, -10, 90)}};
  auto s = makeServer(cfg);
  ASSERT_TRUE(s);
  TestClient c(s->port());
  ASSERT_TRUE(pump(*s, {&c}, [&] { return s->clients() == 1; }));
  s->send(pose(5));
  ASSERT_TRUE(pump(*s, {&c}, [&] { return c.messages.size() >= 2; }));
  EXPECT_EQ(c.messages[1].device, "C3ToReference");
  const core::Se3 T = pose(5).ref_T_head;
  expectTransform(c.messages[1], core::Se3(T.rotation(), T * core::Vec3(-60, -10, 90)),
                  pose(5).wallNs);
  IgtlConfig bad = loopback();
  bad.targets = {{"TooLongName", core::Vec3::Zero()}};
  EXPECT_FALSE(IgtlServer::create(bad).ok());
}

TEST(IgtlServer, TwoClientsGetTheSameStream) {
  auto s = makeServer();
  ASSERT_TRUE(s);
  TestClient a(s->port()), b(s->port());
  ASSERT_TRUE(pump(*s, {&a, &b}, [&] { return s->clients() == 2; }));
  for (int i = 0; i < 30; ++i) s->send(pose(i, i % 7 != 3));
  ASSERT_TRUE(
      pump(*s, {&a, &b}, [&] { return a.messages.size() >= 30 && b.messages.size() >= 30; }));
  ASSERT_EQ(a.messages.size(), b.messages.size());
  for (std::size_t i = 0; i < a.messages.size(); ++i) {
    EXPECT_EQ(a.messages[i].type, b.messages[i].type);
    EXPECT_EQ(a.messages[i].stampNs, b.messages[i].stampNs);
    EXPECT_EQ(a.messages[i].matrix, b.messages[i].matrix);
  }
  EXPECT_EQ(count(a, "STATUS"), 4u);  // i = 3, 10, 17, 24
  EXPECT_EQ(s->counters().accepted, 2u);
}

TEST(IgtlServer, AClientThatStopsReadingIsDroppedAndTheOthersGoOn) {
  IgtlConfig cfg = loopback();
  cfg.clientBufferBytes = 8192;
  cfg.socketSendBytes = 4096;
  auto s = makeServer(cfg);
  ASSERT_TRUE(s);
  TestClient stalled(s->port(), 4096), reader(s->port());
  ASSERT_TRUE(pump(*s, {&reader}, [&] { return s->clients() == 2; }));
  int sent = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (s->counters().slowDropped == 0 && sent < 100000) {
    s->send(pose(sent++));
    s->poll(0);
    (void)reader.read();
  }
  const double sendS = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(s->counters().slowDropped, 1u);
  EXPECT_LT(sendS, 5.0);  // never waited for the stalled client
  EXPECT_EQ(s->clients(), 1u);
  ASSERT_TRUE(pump(*s, {&reader},
                   [&] { return reader.messages.size() >= static_cast<std::size_t>(sent); }));
  EXPECT_EQ(reader.messages.size(), static_cast<std::size_t>(sent));
  expectTransform(reader.messages.back(), pose(sent - 1).ref_T_head, pose(sent - 1).wallNs);
}

// Bad peers: garbage, a huge body size, a disconnect in the middle of a message. Each is dropped
// (or closed) and counted; a well-behaved client beside them gets every pose.
TEST(IgtlServer, BadPeersNeverAffectTheOthers) {
  auto s = makeServer();
  ASSERT_TRUE(s);
  TestClient good(s->port()), garbage(s->port()), huge(s->port()), partial(s->port());
  ASSERT_TRUE(pump(*s, {&good}, [&] { return s->clients() == 4; }));
  std::uint8_t junk[200];
  for (std::size_t i = 0; i < sizeof junk; ++i) junk[i] = static_cast<std::uint8_t>(i * 37 + 11);
  ASSERT_TRUE(garbage.sendBytes(junk, sizeof junk));
  igtl::GetStatusMessage::Pointer m = igtl::GetStatusMessage::New();
  m->SetDeviceName("x");
  m->Pack();
  std::vector<std::uint8_t> h(static_cast<const std::uint8_t*>(m->GetPackPointer()),
                              static_cast<const std::uint8_t*>(m->GetPackPointer()) + 58);
  for (int k = 0; k < 8; ++k) h[static_cast<std::size_t>(42 + k)] = 0xff;  // body size 2^64 - 1
  ASSERT_TRUE(huge.sendBytes(h.data(), h.size()));
  ASSERT_TRUE(partial.sendBytes(m->GetPackPointer(), 30));  // half a header, then gone
  partial.close();
  for (int i = 0; i < 10; ++i) s->send(pose(i));
  ASSERT_TRUE(pump(*s, {&good}, [&] { return s->clients() == 1 && good.messages.size() >= 10; }));
  EXPECT_EQ(s->counters().protocolErrors, 2u);
  EXPECT_EQ(s->counters().closed, 1u);
  EXPECT_EQ(count(good, "TRANSFORM"), 10u);
}

TEST(IgtlServer, RefusesAClientBeyondTheLimit) {
  auto s = makeServer();
  ASSERT_TRUE(s);
  std::vector<std::unique_ptr<TestClient>> cs;
  for (std::size_t i = 0; i <= kIgtlMaxClients; ++i)
    cs.push_back(std::make_unique<TestClient>(s->port()));
  ASSERT_TRUE(pump(*s, {}, [&] { return s->counters().rejected == 1; }));
  EXPECT_EQ(s->clients(), kIgtlMaxClients);
}

TEST(IgtlServer, NoHeapAllocationPerPose) {
  IgtlConfig cfg = loopback();
  cfg.targets = {{"Cz", core::Vec3(0, -10, 120)}};
  auto s = makeServer(cfg);
  ASSERT_TRUE(s);
  ASSERT_TRUE(s->setModel(model(), kWall0).ok());
  TestClient a(s->port()), b(s->port());
  ASSERT_TRUE(pump(*s, {&a, &b}, [&] { return a.messages.size() >= 2 && b.messages.size() >= 2; }));
  IgtlPose poses[4] = {pose(1), pose(2, false), pose(3), pose(4)};
  poses[2].stateChanged = true;
  std::uint8_t sink[65536];
  std::uint64_t allocations = 0;
  {
    nasion::test::AllocationScope scope;
    for (int i = 0; i < 2000; ++i) {
      s->send(poses[i % 4]);
      s->poll(0);
      while (::recv(a.fd(), sink, sizeof sink, MSG_DONTWAIT) > 0) {
      }
      while (::recv(b.fd(), sink, sizeof sink, MSG_DONTWAIT) > 0) {
      }
    }
    allocations = scope.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(s->clients(), 2u);
  EXPECT_EQ(s->counters().slowDropped, 0u);
}

TEST(IgtlReceiver, WholeMessagesInAnyChunkingAndErrorsNameTheOffset) {
  igtl::GetPointMessage::Pointer m = igtl::GetPointMessage::New();
  m->SetDeviceName("HeadModelPoints");
  m->Pack();
  const auto* p = static_cast<const std::uint8_t*>(m->GetPackPointer());
  std::vector<std::uint8_t> two(p, p + m->GetPackSize());
  two.insert(two.end(), p, p + m->GetPackSize());
  IgtlReceiver rx;
  int n = 0;
  for (std::uint8_t byte : two)
    ASSERT_TRUE(rx.feed({&byte, 1}, [&](const IgtlReceived& r) {
      EXPECT_STREQ(r.type, "GET_POINT");
      EXPECT_STREQ(r.device, "HeadModelPoints");
      ++n;
    }));
  EXPECT_EQ(n, 2);
  two[static_cast<std::size_t>(m->GetPackSize())] = 9;  // the second header's version
  rx.reset();
  EXPECT_FALSE(rx.feed(two, [](const IgtlReceived&) {}));
  EXPECT_NE(std::string(rx.error()).find("header at byte 58: version 2305"), std::string::npos)
      << rx.error();
}

}  // namespace
}  // namespace nasion::comms
