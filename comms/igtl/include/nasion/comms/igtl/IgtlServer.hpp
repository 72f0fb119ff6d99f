// The box as an OpenIGTLink server (protocol 2): navigation software (3D Slicer's OpenIGTLinkIF,
// PlusServer's OpenIGTLinkTracker) connects to it as a client. Per pose: a TRANSFORM
// `HeadToReference` (ref_T_head, mm) stamped with the capture's wall-clock time when the pose is
// valid, a STATUS `HeadToReference` with the reason when it is not, a STATUS on every state
// change, and a TRANSFORM `<Name>ToReference` per configured target. On connect: the head model's
// named points (POINT `HeadModelPoints`) and surface (POLYDATA `HeadModelSurface`), in S_head.
//
// No thread of its own: the caller runs poll() on the thread of firmware's table. Everything is
// allocated by create() and setModel(); send() and poll() allocate nothing. Sockets are
// non-blocking: a client whose output buffer would overflow (it stopped reading, or is gone
// without a FIN) is dropped and counted, never waited for.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "nasion/comms/igtl/IgtlWire.hpp"
#include "nasion/tracking/core/Expected.hpp"

namespace nasion::comms {

inline constexpr std::uint16_t kIgtlDefaultPort = 18944;  // the protocol's registered port
inline constexpr std::size_t kIgtlMaxClients = 8;
inline constexpr std::size_t kIgtlMaxTargets = 8;
inline constexpr std::size_t kIgtlMaxTargetName = 9;  // + "ToReference" fits the 20-byte name

struct IgtlTarget {
  std::string name;                     // e.g. "C3": sent as TRANSFORM "C3ToReference"
  core::Vec3 pMm = core::Vec3::Zero();  // the point in S_head, mm
};

struct IgtlConfig {
  std::uint16_t port = kIgtlDefaultPort;  // 0: any free port (tests; see port())
  std::string bindAddress = "0.0.0.0";    // IPv4 address to listen on
  std::size_t clientBufferBytes = 65536;  // per client, beyond the kernel's socket buffer
  int socketSendBytes = 0;                // SO_SNDBUF per client; 0: the kernel's default
  std::vector<IgtlTarget> targets;        // at most kIgtlMaxTargets
};

// The head model as sent on connect (S_head, mm).
struct IgtlModel {
  struct Point {
    std::string name;
    core::Vec3 pMm = core::Vec3::Zero();
  };
  std::vector<Point> points;
  std::vector<std::array<float, 3>> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

// One pose for the server; trivially copyable (it travels through an SPSC queue).
struct IgtlPose {
  std::int64_t wallNs = 0;  // the capture's time on the host wall clock (CLOCK_REALTIME), ns
  core::Se3 ref_T_head;
  bool valid = false;
  bool stateChanged = false;
  std::int32_t stateCode = 0;  // the pipeline state's number (STATUS subcode)
  char status[24] = {};        // tracking status word: TRACKING, COASTING, LOST, ...
  char state[24] = {};         // pipeline state word
  char reason[64] = {};        // why the pose is invalid, or why the state changed
};

struct IgtlCounters {
  std::uint64_t accepted = 0;        // connections accepted
  std::uint64_t rejected = 0;        // refused: kIgtlMaxClients already connected
  std::uint64_t slowDropped = 0;     // dropped: their output buffer overflowed
  std::uint64_t closed = 0;          // the client closed, or its socket failed
  std::uint64_t protocolErrors = 0;  // dropped: they sent what IgtlReceiver refuses
  std::uint64_t received = 0;        // whole messages received from clients
  std::uint64_t transforms = 0, statuses = 0, models = 0;  // messages queued, all clients
};

class IgtlServer {
 public:
  static core::Expected<std::unique_ptr<IgtlServer>> create(const IgtlConfig& config);
  ~IgtlServer();
  IgtlServer(const IgtlServer&) = delete;
  IgtlServer& operator=(const IgtlServer&) = delete;

  // Packs the POINT and POLYDATA messages (with libopenigtlink's classes) that every client gets
  // when it connects or asks (GET_POINT, GET_POLYDATA); clients connected now get them next.
  core::Status setModel(const IgtlModel& model, std::int64_t wallNs);

  // Queues a pose's messages for every connected client (flushed by poll()).
  void send(const IgtlPose& pose) noexcept;
  // Waits at most timeoutMs for the sockets or wake(), then accepts, reads and writes.
  void poll(int timeoutMs) noexcept;
  // Any thread: makes a poll() that is waiting return at once (an eventfd; never blocks).
  void wake() noexcept;
  // Says STATUS SHUT_DOWN to every client, flushes what it can, closes them.
  void shutdown(std::int64_t wallNs) noexcept;

  std::uint16_t port() const noexcept { return m_port; }
  std::size_t clients() const noexcept;
  // The counters (the caller's thread, or after the thread has ended).
  const IgtlCounters& counters() const noexcept { return m_counters; }

 private:
  struct Client;
  IgtlServer(const IgtlConfig& config, int listenFd, int wakeFd, std::uint16_t port);
  void accept() noexcept;
  void queue(std::span<const std::uint8_t> bytes) noexcept;
  bool flush(Client& c) noexcept;
  bool receive(Client& c) noexcept;
  void drop(Client& c, std::uint64_t& counter) noexcept;

  IgtlConfig m_config;
  int m_listenFd = -1, m_wakeFd = -1;
  std::uint16_t m_port = 0;
  std::vector<std::uint8_t> m_model;  // packed POINT + POLYDATA
  std::vector<Client> m_clients;      // kIgtlMaxClients slots
  std::array<std::string, kIgtlMaxTargets> m_targetNames;
  IgtlCounters m_counters;
};

}  // namespace nasion::comms
