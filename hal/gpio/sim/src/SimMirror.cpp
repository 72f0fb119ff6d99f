#include "nasion/hal/gpio/SimMirror.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <new>

namespace nasion::hal::gpio {
namespace {

constexpr char kMagic[8] = {'N', 'G', 'P', 'I', 'O', 'S', 'M', '1'};

std::size_t mirrorSize(std::uint32_t slots) {
  return sizeof(SimMirrorHeader) + slots * sizeof(SimMirrorSlot);
}

core::Error sysError(const std::string& path, const char* what) {
  std::string m = "gpio: sim mirror " + path;
  m += ": ";
  m += what;
  m += ": ";
  m += std::strerror(errno);
  return core::makeError(m);
}

}  // namespace

std::int64_t monotonicNs() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

core::Expected<SimMirror> SimMirror::create(const std::string& path,
                                            const std::vector<std::string>& lines) {
  if (lines.size() > kSimMirrorMaxSlots)
    return core::makeError("gpio: sim mirror " + path + ": more than 16 lines");
  for (const std::string& l : lines) {
    if (l.size() >= sizeof(SimMirrorSlot::name)) {
      std::string m = "gpio: sim mirror " + path;
      m += ": line name '";
      m += l;
      m += "' too long";
      return core::makeError(m);
    }
  }
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return sysError(path, "open");
  const auto n = static_cast<std::uint32_t>(lines.size());
  const std::size_t size = mirrorSize(n);
  if (::ftruncate(fd, static_cast<off_t>(size)) != 0) {
    auto e = sysError(path, "ftruncate");
    ::close(fd);
    return e;
  }
  void* base = ::mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  ::close(fd);
  if (base == MAP_FAILED) return sysError(path, "mmap");
  auto* h = static_cast<SimMirrorHeader*>(base);
  std::memcpy(h->magic, kMagic, sizeof kMagic);
  h->slots = n;
  auto* slots = reinterpret_cast<SimMirrorSlot*>(h + 1);
  for (std::uint32_t i = 0; i < n; ++i) {
    SimMirrorSlot* s = new (&slots[i]) SimMirrorSlot{};  // the file is zeroed: all low
    std::memcpy(s->name, lines[i].c_str(), lines[i].size() + 1);
  }
  return SimMirror(base, size);
}

core::Expected<SimMirror> SimMirror::open(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) return sysError(path, "open");
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    auto e = sysError(path, "fstat");
    ::close(fd);
    return e;
  }
  const auto size = static_cast<std::size_t>(st.st_size);
  if (size < sizeof(SimMirrorHeader)) {
    ::close(fd);
    return core::makeError("gpio: sim mirror " + path + ": " + std::to_string(size) +
                           " bytes, shorter than its header");
  }
  void* base = ::mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  ::close(fd);
  if (base == MAP_FAILED) return sysError(path, "mmap");
  SimMirror m(base, size);
  const auto* h = static_cast<const SimMirrorHeader*>(base);
  if (std::memcmp(h->magic, kMagic, sizeof kMagic) != 0)
    return core::makeError("gpio: sim mirror " + path + ": offset 0: not a mirror (magic)");
  if (h->slots > kSimMirrorMaxSlots || mirrorSize(h->slots) > size)
    return core::makeError("gpio: sim mirror " + path + ": offset 8: " + std::to_string(h->slots) +
                           " slots do not fit in " + std::to_string(size) + " bytes");
  return m;
}

SimMirror::SimMirror(SimMirror&& o) noexcept : m_base(o.m_base), m_size(o.m_size) {
  o.m_base = nullptr;
  o.m_size = 0;
}

SimMirror& SimMirror::operator=(SimMirror&& o) noexcept {
  if (this != &o) {
    if (m_base) ::munmap(m_base, m_size);
    m_base = o.m_base;
    m_size = o.m_size;
    o.m_base = nullptr;
    o.m_size = 0;
  }
  return *this;
}

SimMirror::~SimMirror() {
  if (m_base) ::munmap(m_base, m_size);
}

SimMirrorSlot* SimMirror::slot(const std::string& line) const noexcept {
  if (!m_base) return nullptr;
  auto* h = static_cast<SimMirrorHeader*>(m_base);
  auto* slots = reinterpret_cast<SimMirrorSlot*>(h + 1);
  for (std::uint32_t i = 0; i < h->slots; ++i) {
    if (std::strncmp(slots[i].name, line.c_str(), sizeof(SimMirrorSlot::name)) == 0)
      return &slots[i];
  }
  return nullptr;
}

void SimMirror::record(SimMirrorSlot& s, bool high) noexcept {
  const std::uint32_t v = high ? 1 : 0;
  if (s.level.exchange(v) != v) {
    s.changedNs.store(monotonicNs());
    s.changes.fetch_add(1);
  }
  s.writes.fetch_add(1);
}

}  // namespace nasion::hal::gpio
