#include "nasion/comms/igtl/IgtlServer.hpp"

#include <arpa/inet.h>
#include <igtlPointMessage.h>
#include <igtlPolyDataMessage.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace nasion::comms {

namespace {

constexpr const char* kHeadDevice = "HeadToReference";

core::Error socketError(const IgtlConfig& c, const char* what) {
  return core::makeError("igtl: " + c.bindAddress + ":" + std::to_string(c.port) + ": " + what +
                         ": " + std::strerror(errno));
}

// A packed libopenigtlink message's bytes.
void appendPacked(igtl::MessageBase& m, std::vector<std::uint8_t>& out) {
  m.Pack();
  const auto* p = static_cast<const std::uint8_t*>(m.GetPackPointer());
  out.insert(out.end(), p, p + m.GetPackSize());
}

}  // namespace

struct IgtlServer::Client {
  int fd = -1;
  std::unique_ptr<std::uint8_t[]> ring;  // clientBufferBytes
  std::uint64_t head = 0, tail = 0;      // bytes queued, bytes sent (ring positions mod size)
  std::size_t modelSent = 0;
  bool modelPending = false;  // sending the model now (before the ring)
  bool modelWanted = false;   // asked for (GET_POINT, GET_POLYDATA): once the ring is empty
  IgtlReceiver rx;
};

core::Expected<std::unique_ptr<IgtlServer>> IgtlServer::create(const IgtlConfig& config) {
  if (config.targets.size() > kIgtlMaxTargets)
    return core::makeError("igtl.targets: " + std::to_string(config.targets.size()) +
                           " targets, at most " + std::to_string(kIgtlMaxTargets));
  for (const IgtlTarget& t : config.targets) {
    if (t.name.empty() || t.name.size() > kIgtlMaxTargetName)
      return core::makeError("igtl.targets: '" + t.name + "': a name of 1 to " +
                             std::to_string(kIgtlMaxTargetName) + " characters");
  }
  if (config.clientBufferBytes < 4096)
    return core::makeError("igtl: client buffer of " + std::to_string(config.clientBufferBytes) +
                           " bytes, at least 4096");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(config.port);
  if (::inet_pton(AF_INET, config.bindAddress.c_str(), &addr.sin_addr) != 1)
    return core::makeError("igtl: '" + config.bindAddress + "' is not an IPv4 address");
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return socketError(config, "socket");
  const int one = 1;
  (void)::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0 ||
      ::listen(fd, static_cast<int>(kIgtlMaxClients)) != 0) {
    core::Error e = socketError(config, "bind/listen");
    ::close(fd);
    return e;
  }
  socklen_t len = sizeof addr;
  (void)::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  const int wake = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake < 0) {
    core::Error e = socketError(config, "eventfd");
    ::close(fd);
    return e;
  }
  return std::unique_ptr<IgtlServer>(new IgtlServer(config, fd, wake, ntohs(addr.sin_port)));
}

IgtlServer::IgtlServer(const IgtlConfig& config, int listenFd, int wakeFd, std::uint16_t port)
    : m_config(config), m_listenFd(listenFd), m_wakeFd(wakeFd), m_port(port) {
  m_clients.resize(kIgtlMaxClients);
  for (Client& c : m_clients) c.ring = std::make_unique<std::uint8_t[]>(config.clientBufferBytes);
  for (std::size_t i = 0; i < config.targets.size(); ++i)
    m_targetNames[i] = config.targets[i].name + "ToReference";
}

IgtlServer::~IgtlServer() {
  for (Client& c : m_clients) {
    if (c.fd >= 0) ::close(c.fd);
  }
  ::close(m_listenFd);
  ::close(m_wakeFd);
}

core::Status IgtlServer::setModel(const IgtlModel& model, std::int64_t wallNs) {
  for (const Client& c : m_clients) {
    if (c.fd >= 0 && c.modelPending)
      return core::makeError("igtl: the model changed while a client was receiving it");
  }
  const std::uint64_t stamp = igtlTimestamp(wallNs);
  const auto sec = static_cast<unsigned>(stamp >> 32);
  const auto frac = static_cast<unsigned>(stamp & 0xffffffffu);
  std::vector<std::uint8_t> bytes;

  igtl::PointMessage::Pointer points = igtl::PointMessage::New();
  points->SetDeviceName("HeadModelPoints");
  points->SetTimeStamp(sec, frac);
  for (const IgtlModel::Point& p : model.points) {
    igtl::PointElement::Pointer e = igtl::PointElement::New();
    e->SetName(p.name.c_str());
    e->SetGroupName("Landmark");
    e->SetRGBA(255, 255, 0, 255);
    e->SetPosition(static_cast<float>(p.pMm.x()), static_cast<float>(p.pMm.y()),
                   static_cast<float>(p.pMm.z()));
    e->SetRadius(2.0f);
    e->SetOwner("HeadModelSurface");
    points->AddPointElement(e);
  }
  appendPacked(*points, bytes);

  igtl::PolyDataMessage::Pointer surface = igtl::PolyDataMessage::New();
  surface->SetDeviceName("HeadModelSurface");
  surface->SetTimeStamp(sec, frac);
  igtl::PolyDataPointArray::Pointer vertices = igtl::PolyDataPointArray::New();
  for (const auto& v : model.vertices) vertices->AddPoint(v[0], v[1], v[2]);
  igtl::PolyDataCellArray::Pointer polygons = igtl::PolyDataCellArray::New();
  for (const auto& t : model.triangles) {
    if (t[0] >= model.vertices.size() || t[1] >= model.vertices.size() ||
        t[2] >= model.vertices.size())
      return core::makeError("igtl: a triangle of the head model names a vertex beyond " +
                             std::to_string(model.vertices.size()));
    igtlUint32 ids[3] = {t[0], t[1], t[2]};
    polygons->AddCell(3, ids);
  }
  surface->SetPoints(vertices);
  surface->SetPolygons(polygons);
  appendPacked(*surface, bytes);

  m_model = std::move(bytes);
  for (Client& c : m_clients) c.modelWanted = c.fd >= 0;
  return core::Ok{};
}

void IgtlServer::send(const IgtlPose& pose) noexcept {
  if (!pose.valid || pose.stateChanged) {
    std::array<std::uint8_t, kIgtlStatusMaxBytes> msg{};
    char text[kIgtlStatusTextMax + 1];
    std::snprintf(text, sizeof text, "%s%s%s (state %s)", pose.status, pose.reason[0] ? ": " : "",
                  pose.reason, pose.state);
    const std::size_t n =
        encodeStatus(kHeadDevice, pose.valid ? IgtlStatusCode::Ok : IgtlStatusCode::NotReady,
                     pose.stateCode, pose.status, text, pose.wallNs, msg);
    queue({msg.data(), n});
    ++m_counters.statuses;
  }
  if (pose.valid) {
    std::array<std::uint8_t, kIgtlTransformBytes> msg{};
    encodeTransform(kHeadDevice, pose.ref_T_head, pose.wallNs, msg);
    queue(msg);
    ++m_counters.transforms;
    for (std::size_t i = 0; i < m_config.targets.size(); ++i) {
      // ref_T_target: the head's rotation, the target's position in S_ref.
      const core::Se3 ref_T_target(pose.ref_T_head.rotation(),
                                   pose.ref_T_head * m_config.targets[i].pMm);
      encodeTransform(m_targetNames[i].c_str(), ref_T_target, pose.wallNs, msg);
      queue(msg);
      ++m_counters.transforms;
    }
  }
  for (Client& c : m_clients) {
    if (c.fd >= 0 && !flush(c)) drop(c, m_counters.closed);
  }
}

void IgtlServer::queue(std::span<const std::uint8_t> bytes) noexcept {
  const std::size_t cap = m_config.clientBufferBytes;
  for (Client& c : m_clients) {
    if (c.fd < 0) continue;
    if (cap - (c.head - c.tail) < bytes.size()) {
      drop(c, m_counters.slowDropped);  // it stopped reading: never wait for it
      continue;
    }
    std::size_t at = c.head % cap;
    const std::size_t first = std::min(bytes.size(), cap - at);
    std::memcpy(c.ring.get() + at, bytes.data(), first);
    std::memcpy(c.ring.get(), bytes.data() + first, bytes.size() - first);
    c.head += bytes.size();
  }
}

bool IgtlServer::flush(Client& c) noexcept {
  const auto sendSome = [&](const std::uint8_t* p, std::size_t n) -> long {
    const ssize_t r = ::send(c.fd, p, n, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (r < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR ? 0 : -1;
    return r;
  };
  // The model goes between whole messages: only once what is queued has gone.
  if (c.modelWanted && !c.modelPending && c.head == c.tail && !m_model.empty()) {
    c.modelWanted = false;
    c.modelPending = true;
    c.modelSent = 0;
    ++m_counters.models;
  }
  while (c.modelPending) {
    const long r = sendSome(m_model.data() + c.modelSent, m_model.size() - c.modelSent);
    if (r < 0) return false;
    if (r == 0) return true;
    c.modelSent += static_cast<std::size_t>(r);
    c.modelPending = c.modelSent < m_model.size();
  }
  const std::size_t cap = m_config.clientBufferBytes;
  while (c.tail < c.head) {
    const std::size_t at = c.tail % cap;
    const long r =
        sendSome(c.ring.get() + at,
                 std::min<std::size_t>(static_cast<std::size_t>(c.head - c.tail), cap - at));
    if (r < 0) return false;
    if (r == 0) return true;
    c.tail += static_cast<std::uint64_t>(r);
  }
  return true;
}

bool IgtlServer::receive(Client& c) noexcept {
  std::uint8_t buf[4096];
  while (true) {
    const ssize_t n = ::recv(c.fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n == 0) return false;  // closed (perhaps in the middle of a message)
    if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
    const bool ok = c.rx.feed({buf, static_cast<std::size_t>(n)}, [&](const IgtlReceived& m) {
      ++m_counters.received;
      if (std::strcmp(m.type, "GET_POINT") == 0 || std::strcmp(m.type, "GET_POLYDATA") == 0)
        c.modelWanted = true;
    });
    if (!ok) {
      drop(c, m_counters.protocolErrors);
      return true;  // dropped and counted already
    }
  }
}

void IgtlServer::accept() noexcept {
  while (true) {
    const int fd = ::accept4(m_listenFd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;
    Client* slot = nullptr;
    for (Client& c : m_clients) {
      if (c.fd < 0) {
        slot = &c;
        break;
      }
    }
    if (slot == nullptr) {
      ::close(fd);
      ++m_counters.rejected;
      continue;
    }
    const int one = 1;
    (void)::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);  // a pose is one segment
    if (m_config.socketSendBytes > 0)
      (void)::setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &m_config.socketSendBytes,
                         sizeof m_config.socketSendBytes);
    slot->fd = fd;
    slot->head = slot->tail = 0;
    slot->modelPending = false;
    slot->modelWanted = !m_model.empty();
    slot->rx.reset();
    ++m_counters.accepted;
    if (!flush(*slot)) drop(*slot, m_counters.closed);
  }
}

void IgtlServer::poll(int timeoutMs) noexcept {
  std::array<pollfd, 2 + kIgtlMaxClients> fds{};
  fds[0] = {m_listenFd, POLLIN, 0};
  fds[1] = {m_wakeFd, POLLIN, 0};
  for (std::size_t i = 0; i < kIgtlMaxClients; ++i) {
    const Client& c = m_clients[i];
    const bool pending = c.modelPending || c.modelWanted || c.tail < c.head;
    fds[2 + i] = {c.fd, static_cast<short>(POLLIN | (pending ? POLLOUT : 0)), 0};  // -1: ignored
  }
  if (::poll(fds.data(), fds.size(), timeoutMs) <= 0) return;
  if (fds[1].revents & POLLIN) {
    std::uint64_t v;
    (void)!::read(m_wakeFd, &v, sizeof v);
  }
  for (std::size_t i = 0; i < kIgtlMaxClients; ++i) {
    Client& c = m_clients[i];
    const short ev = fds[2 + i].revents;
    if (c.fd < 0 || ev == 0) continue;
    if ((ev & (POLLIN | POLLHUP | POLLERR)) && !receive(c)) {
      drop(c, m_counters.closed);
      continue;
    }
    if (c.fd >= 0 && (ev & POLLOUT) && !flush(c)) drop(c, m_counters.closed);
  }
  if (fds[0].revents & POLLIN) accept();
}

void IgtlServer::wake() noexcept {
  const std::uint64_t one = 1;
  (void)!::write(m_wakeFd, &one, sizeof one);
}

void IgtlServer::shutdown(std::int64_t wallNs) noexcept {
  std::array<std::uint8_t, kIgtlStatusMaxBytes> msg{};
  const std::size_t n = encodeStatus(kHeadDevice, IgtlStatusCode::ShutDown, 0, "SHUT_DOWN",
                                     "nasion is stopping", wallNs, msg);
  queue({msg.data(), n});
  for (Client& c : m_clients) {
    if (c.fd < 0) continue;
    (void)flush(c);
    ::close(c.fd);
    c.fd = -1;
  }
}

std::size_t IgtlServer::clients() const noexcept {
  std::size_t n = 0;
  for (const Client& c : m_clients) n += c.fd >= 0 ? 1 : 0;
  return n;
}

void IgtlServer::drop(Client& c, std::uint64_t& counter) noexcept {
  ::close(c.fd);
  c.fd = -1;
  c.modelPending = c.modelWanted = false;
  ++counter;
}

}  // namespace nasion::comms
