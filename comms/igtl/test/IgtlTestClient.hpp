// The tests' OpenIGTLink client: a loopback TCP connection whose bytes are decoded with
// libopenigtlink's own message classes (CRC checked), so what the server encodes is read back by
// the library Slicer and PLUS use. Single-threaded: read() takes what has arrived.
#pragma once

#include <arpa/inet.h>
#include <igtlMessageHeader.h>
#include <igtlPointMessage.h>
#include <igtlPolyDataMessage.h>
#include <igtlStatusMessage.h>
#include <igtlTransformMessage.h>
#include <igtl_header.h>
#include <igtl_util.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace nasion::comms::test {

struct Received {
  std::string type, device;
  std::int64_t stampNs = 0;
  bool crcOk = false;
  std::array<float, 12> matrix{};  // TRANSFORM: R (column by column), then t (mm)
  int code = 0;                    // STATUS
  long long subcode = 0;
  std::string errorName, text;
  std::vector<std::string> pointNames;  // POINT
  std::vector<std::array<float, 3>> points;
  int vertices = 0, polygons = 0;  // POLYDATA
  std::array<unsigned, 3> firstPolygon{};
};

class TestClient {
 public:
  // receiveBytes > 0: SO_RCVBUF (a small one makes a client that stops reading fill up fast).
  explicit TestClient(std::uint16_t port, int receiveBytes = 0) {
    m_fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (receiveBytes > 0)
      (void)::setsockopt(m_fd, SOL_SOCKET, SO_RCVBUF, &receiveBytes, sizeof receiveBytes);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    m_connected = ::connect(m_fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~TestClient() { close(); }
  TestClient(const TestClient&) = delete;
  TestClient& operator=(const TestClient&) = delete;

  bool connected() const { return m_connected; }
  int fd() const { return m_fd; }
  void close() {
    if (m_fd >= 0) ::close(m_fd);
    m_fd = -1;
  }
  bool sendBytes(const void* p, std::size_t n) {
    return ::send(m_fd, p, n, MSG_NOSIGNAL) == static_cast<ssize_t>(n);
  }
  // Reads what has arrived; false once the server closed the connection.
  bool read() {
    std::uint8_t buf[65536];
    while (true) {
      const ssize_t n = ::recv(m_fd, buf, sizeof buf, MSG_DONTWAIT);
      if (n == 0) return false;
      if (n < 0) break;
      m_bytes.insert(m_bytes.end(), buf, buf + n);
    }
    decode();
    return true;
  }
  std::vector<Received> messages;

 private:
  void decode() {
    std::size_t at = 0;
    while (m_bytes.size() - at >= IGTL_HEADER_SIZE) {
      igtl::MessageHeader::Pointer h = igtl::MessageHeader::New();
      h->InitPack();
      std::memcpy(h->GetPackPointer(), m_bytes.data() + at, IGTL_HEADER_SIZE);
      h->Unpack();
      const std::size_t body = h->GetBodySizeToRead();
      if (m_bytes.size() - at < IGTL_HEADER_SIZE + body) break;
      Received r;
      r.type = h->GetDeviceType();
      r.device = h->GetDeviceName();
      unsigned sec = 0, frac = 0;
      h->GetTimeStamp(&sec, &frac);
      r.stampNs = static_cast<std::int64_t>(sec) * 1'000'000'000 +
                  static_cast<std::int64_t>(igtl_frac_to_nanosec(frac));
      const std::uint8_t* b = m_bytes.data() + at + IGTL_HEADER_SIZE;
      if (r.type == "TRANSFORM") {
        auto m = unpack<igtl::TransformMessage>(h, b, body, r);
        igtl::Matrix4x4 M;
        m->GetMatrix(M);
        for (int c = 0; c < 4; ++c)
          for (int row = 0; row < 3; ++row)
            r.matrix[static_cast<std::size_t>(c * 3 + row)] = M[row][c];
      } else if (r.type == "STATUS") {
        auto m = unpack<igtl::StatusMessage>(h, b, body, r);
        r.code = m->GetCode();
        r.subcode = static_cast<long long>(m->GetSubCode());
        r.errorName = m->GetErrorName();
        r.text = m->GetStatusString();
      } else if (r.type == "POINT") {
        auto m = unpack<igtl::PointMessage>(h, b, body, r);
        for (int i = 0; i < m->GetNumberOfPointElement(); ++i) {
          igtl::PointElement::Pointer e;
          m->GetPointElement(i, e);
          r.pointNames.emplace_back(e->GetName());
          std::array<float, 3> p{};
          e->GetPosition(p.data());
          r.points.push_back(p);
        }
      } else if (r.type == "POLYDATA") {
        auto m = unpack<igtl::PolyDataMessage>(h, b, body, r);
        r.vertices = m->GetPoints() ? m->GetPoints()->GetNumberOfPoints() : 0;
        r.polygons = m->GetPolygons() ? m->GetPolygons()->GetNumberOfCells() : 0;
        if (r.polygons > 0) {
          igtlUint32 ids[3] = {0, 0, 0};
          m->GetPolygons()->GetCell(0, ids);
          r.firstPolygon = {ids[0], ids[1], ids[2]};
        }
      }
      messages.push_back(std::move(r));
      at += IGTL_HEADER_SIZE + body;
    }
    m_bytes.erase(m_bytes.begin(), m_bytes.begin() + static_cast<std::ptrdiff_t>(at));
  }
  template <class M>
  typename M::Pointer unpack(igtl::MessageHeader::Pointer& h, const std::uint8_t* body,
                             std::size_t n, Received& r) {
    typename M::Pointer m = M::New();
    m->SetMessageHeader(h);
    m->AllocatePack();
    std::memcpy(m->GetPackBodyPointer(), body, n);
    r.crcOk = (m->Unpack(1) & igtl::MessageHeader::UNPACK_BODY) != 0;
    return m;
  }

  int m_fd = -1;
  bool m_connected = false;
  std::vector<std::uint8_t> m_bytes;
};

}  // namespace nasion::comms::test
