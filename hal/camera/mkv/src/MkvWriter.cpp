// The recording writer on libmatroska/libebml. This is the only file that includes their
// headers. Element layout follows the SDK's recorder (record.cpp, matroska_write.cpp).
#include "nasion/hal/camera/mkv/MkvWriter.hpp"
#include "nasion/tracking/core/Random.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <ebml/EbmlHead.h>
#include <ebml/EbmlSubHead.h>
#include <ebml/EbmlVoid.h>
#include <ebml/IOCallback.h>
#include <matroska/KaxAttached.h>
#include <matroska/KaxAttachments.h>
#include <matroska/KaxBlock.h>
#include <matroska/KaxCluster.h>
#include <matroska/KaxCues.h>
#include <matroska/KaxInfo.h>
#include <matroska/KaxInfoData.h>
#include <matroska/KaxSeekHead.h>
#include <matroska/KaxSegment.h>
#include <matroska/KaxSemantic.h>
#include <matroska/KaxTag.h>
#include <matroska/KaxTags.h>
#include <matroska/KaxTrackEntryData.h>
#include <matroska/KaxTrackVideo.h>
#include <matroska/KaxTracks.h>
#include <matroska/KaxVersion.h>
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <limits>
#include <random>
#include <stdexcept>

namespace nasion::hal::mkv {

using core::makeError;
using core::Ok;
using core::Status;
namespace ebml = libebml;
namespace mk = libmatroska;

namespace {

constexpr const char* kWritingApp = "nasion-0.1 (k4arecord-compatible)";

// libebml output straight to a file descriptor: no user-space buffer, so every rendered cluster
// is in the kernel (and survives the writer being killed) as soon as Render returns.
class FdIo final : public ebml::IOCallback {
 public:
  explicit FdIo(int fd) : m_fd(fd) {}
  ~FdIo() override { FdIo::close(); }
  ::uint32 read(void* buffer, size_t size) override {
    const ssize_t n = ::read(m_fd, buffer, size);
    return n < 0 ? 0 : static_cast<::uint32>(n);
  }
  void setFilePointer(::int64 offset, ebml::seek_mode mode) override {
    const int whence = mode == ebml::seek_beginning ? SEEK_SET
                       : mode == ebml::seek_current ? SEEK_CUR
                                                    : SEEK_END;
    if (::lseek(m_fd, offset, whence) < 0) throw std::runtime_error(std::strerror(errno));
  }
  size_t write(const void* buffer, size_t size) override {
    const auto* p = static_cast<const std::uint8_t*>(buffer);
    size_t done = 0;
    while (done < size) {
      const ssize_t n = ::write(m_fd, p + done, size - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) throw std::runtime_error(std::string("write failed: ") + std::strerror(errno));
      done += static_cast<size_t>(n);
    }
    return done;
  }
  ::uint64 getFilePointer() override {
    const off_t p = ::lseek(m_fd, 0, SEEK_CUR);
    return p < 0 ? 0 : static_cast<::uint64>(p);
  }
  void close() override {
    if (m_fd >= 0) ::close(m_fd);
    m_fd = -1;
  }

 private:
  int m_fd;
};

// Track and attachment UIDs: a SplitMix64 sequence from RecordingSpec::uidSeed for byte-identical
// files (the synthetic generator), or from 64 bits of the system's entropy (random UIDs, as
// k4arecorder writes).
class UidSource {
 public:
  explicit UidSource(std::uint64_t seed) : m_rng{seed != 0 ? seed : entropy()} {}
  std::uint64_t next() {
    std::uint64_t v;
    do {
      v = m_rng.next() & ((std::uint64_t{1} << 60) - 1);
    } while (v == 0);
    return v;
  }

 private:
  static std::uint64_t entropy() {
    std::random_device rd;
    return (std::uint64_t{rd()} << 32) ^ rd();
  }
  core::SplitMix64 m_rng;
};

struct Item {
  int track;  // index into Impl::tracks
  std::int64_t tsUs;
  std::vector<std::uint8_t> data;
};

}  // namespace

bool isValidK4aName(std::string_view name) noexcept {
  if (name.empty()) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
}

struct MkvWriter::Impl {
  struct Track {
    mk::KaxTrackEntry* entry = nullptr;
    bool subtitle = false;
    std::uint64_t number = 0;
    std::uint64_t uid = 0;
  };

  RecordingSpec spec;
  UidSource uids{0};
  std::string path;
  FdIo io;
  mk::KaxSegment segment;
  ebml::EbmlVoid seekVoid;
  ebml::EbmlVoid infoVoid;
  std::vector<Track> tracks;
  int color = -1, depth = -1, ir = -1, imu = -1;
  std::vector<int> custom;
  std::uint64_t calibrationUid = 0;

  bool headerWritten = false;
  bool closed = false;
  std::string failure;  // set once a write failed; every later call reports it
  std::int64_t startOffsetUs = 0;
  std::vector<Item> pending;
  std::int64_t pendingMin = 0, pendingMax = 0;
  std::int64_t writtenMaxUs = std::numeric_limits<std::int64_t>::min();
  std::int64_t maxTsUs = 0;
  std::int64_t lastCueUs = -1;
  bool cuesWritten = false;

  Impl(std::string p, int fd) : path(std::move(p)), io(fd) {}

  int addTrack(std::string_view name, std::uint8_t type, std::string_view codec,
               const std::uint8_t* codecPrivate, std::size_t codecPrivateSize) {
    auto& list = GetChild<mk::KaxTracks>(segment);
    auto* t = new mk::KaxTrackEntry();
    list.PushElement(*t);  // owned by the segment
    t->SetGlobalTimecodeScale(kTimecodeScaleNs);
    Track tr{t, type == kTrackSubtitle, tracks.size() + 1, uids.next()};
    GetChild<mk::KaxTrackNumber>(*t).SetValue(tr.number);
    GetChild<mk::KaxTrackUID>(*t).SetValue(tr.uid);
    GetChild<mk::KaxTrackType>(*t).SetValue(type);
    GetChild<mk::KaxTrackName>(*t).SetValueUTF8(std::string(name));
    GetChild<mk::KaxCodecID>(*t).SetValue(std::string(codec));
    t->EnableLacing(true);
    if (codecPrivate != nullptr && codecPrivateSize > 0) {
      GetChild<mk::KaxCodecPrivate>(*t).CopyBuffer(codecPrivate,
                                                   static_cast<::uint32>(codecPrivateSize));
    }
    tracks.push_back(tr);
    return static_cast<int>(tracks.size() - 1);
  }

  void setVideo(int track, const BitmapInfoHeader& h) {
    auto* t = tracks[static_cast<std::size_t>(track)].entry;
    GetChild<mk::KaxTrackDefaultDuration>(*t).SetValue(1'000'000'000ULL /
                                                       static_cast<unsigned>(spec.config.fps));
    auto& video = GetChild<mk::KaxTrackVideo>(*t);
    GetChild<mk::KaxVideoPixelWidth>(video).SetValue(h.width);
    GetChild<mk::KaxVideoPixelHeight>(video).SetValue(h.height);
  }

  void addTag(std::string_view name, const std::string& value, const char* targetType,
              std::uint64_t trackUid, std::uint64_t attachmentUid) {
    auto& tags = GetChild<mk::KaxTags>(segment);
    auto* tag = new mk::KaxTag();
    tags.PushElement(*tag);
    auto& targets = GetChild<mk::KaxTagTargets>(*tag);
    if (targetType == nullptr) {
      GetChild<mk::KaxTagTrackUID>(targets).SetValue(0);  // the whole file
    } else {
      GetChild<mk::KaxTagTargetType>(targets).SetValue(targetType);
      if (trackUid != 0) GetChild<mk::KaxTagTrackUID>(targets).SetValue(trackUid);
      if (attachmentUid != 0) GetChild<mk::KaxTagAttachmentUID>(targets).SetValue(attachmentUid);
    }
    auto& simple = GetChild<mk::KaxTagSimple>(*tag);
    GetChild<mk::KaxTagName>(simple).SetValueUTF8(std::string(name));
    GetChild<mk::KaxTagString>(simple).SetValueUTF8(value);
  }

  void trackTag(std::string_view name, int track, const std::string& value) {
    addTag(name, value, "TRACK", tracks[static_cast<std::size_t>(track)].uid, 0);
  }

  void writeHeader() {
    const DeviceConfig& c = spec.config;
    // Tags, in record.cpp's order.
    if (color >= 0) {
      trackTag(tag::kColorTrack, color,
               std::to_string(tracks[static_cast<std::size_t>(color)].uid));
      trackTag(tag::kColorMode, color, std::string(colorModeString(c)));
    }
    if (depth >= 0) {
      trackTag(tag::kDepthTrack, depth,
               std::to_string(tracks[static_cast<std::size_t>(depth)].uid));
      trackTag(tag::kDepthMode, depth, core::toString(c.depthMode));
    } else if (ir >= 0 && c.depthMode == DepthMode::PassiveIr) {
      addTag(tag::kDepthMode, "PASSIVE_IR", nullptr, 0, 0);
    }
    if (ir >= 0) {
      trackTag(tag::kIrTrack, ir, std::to_string(tracks[static_cast<std::size_t>(ir)].uid));
      trackTag(tag::kIrMode, ir, c.depthMode == DepthMode::PassiveIr ? "PASSIVE" : "ACTIVE");
    }
    if (color >= 0 && depth >= 0) {
      addTag(tag::kDepthDelayNs, std::to_string(c.depthDelayOffColorUs * 1000), nullptr, 0, 0);
    }
    addTag(tag::kWiredSyncMode, toString(c.syncMode), nullptr, 0, 0);
    if (c.syncMode == WiredSyncMode::Subordinate) {
      addTag(tag::kSubordinateDelayNs, std::to_string(c.subordinateDelayOffMasterUs * 1000),
             nullptr, 0, 0);
    }
    if (!spec.device.colorFirmware.empty()) {
      addTag(tag::kColorFirmware, spec.device.colorFirmware, nullptr, 0, 0);
    }
    if (!spec.device.depthFirmware.empty()) {
      addTag(tag::kDepthFirmware, spec.device.depthFirmware, nullptr, 0, 0);
    }
    if (!spec.device.serial.empty()) addTag(tag::kSerial, spec.device.serial, nullptr, 0, 0);
    if (!spec.calibrationJson.empty()) {
      auto& attachments = GetChild<mk::KaxAttachments>(segment);
      auto* file = new mk::KaxAttached();
      attachments.PushElement(*file);
      calibrationUid = uids.next();
      GetChild<mk::KaxFileName>(*file).SetValueUTF8(std::string(kCalibrationFileName));
      GetChild<mk::KaxMimeType>(*file).SetValue(std::string(kAttachmentMime));
      GetChild<mk::KaxFileUID>(*file).SetValue(calibrationUid);
      GetChild<mk::KaxFileData>(*file).CopyBuffer(
          reinterpret_cast<const ::binary*>(spec.calibrationJson.data()),
          static_cast<::uint32>(spec.calibrationJson.size()));
      addTag(tag::kCalibrationFile, std::string(kCalibrationFileName), "ATTACHMENT", 0,
             calibrationUid);
    }
    if (imu >= 0) {
      trackTag(tag::kImuTrack, imu, std::to_string(tracks[static_cast<std::size_t>(imu)].uid));
      trackTag(tag::kImuMode, imu, "ON");
    }
    for (std::size_t i = 0; i < custom.size(); ++i) {
      const int t = custom[i];
      trackTag(std::string(kCustomTrackTagPrefix) + spec.customTracks[i].name, t,
               std::to_string(tracks[static_cast<std::size_t>(t)].uid));
    }
    addTag(tag::kStartOffsetNs, std::to_string(startOffsetUs * 1000), nullptr, 0, 0);

    ebml::EbmlHead head;
    GetChild<ebml::EDocType>(head).SetValue("matroska");
    GetChild<ebml::EDocTypeVersion>(head).SetValue(2);
    GetChild<ebml::EDocTypeReadVersion>(head).SetValue(2);
    head.Render(io, true);
    segment.SetSizeInfinite(true);  // "unknown" (all ones) until close() writes the real size
    segment.WriteHead(io, 8);
    seekVoid.SetSize(1024);
    seekVoid.Render(io);
    infoVoid.SetSize(256);
    infoVoid.Render(io);

    auto& info = GetChild<mk::KaxInfo>(segment);
    GetChild<mk::KaxTimecodeScale>(info).SetValue(kTimecodeScaleNs);
    GetChild<mk::KaxMuxingApp>(info).SetValueUTF8("libmatroska-" + mk::KaxCodeVersion);
    GetChild<mk::KaxWritingApp>(info).SetValueUTF8(kWritingApp);
    GetChild<mk::KaxDateUTC>(info).SetEpochDate(
        spec.dateUtc != 0 ? static_cast<std::int64_t>(spec.dateUtc) : std::time(nullptr));
    GetChild<mk::KaxTitle>(info).SetValueUTF8("Azure Kinect");
    infoVoid.ReplaceWith(info, io, true);  // Info now, so a killed recording still has it

    GetChild<mk::KaxTracks>(segment).Render(io);
    if (calibrationUid != 0) GetChild<mk::KaxAttachments>(segment).Render(io);
    auto& tags = GetChild<mk::KaxTags>(segment);
    tags.EnableChecksum();
    tags.Render(io);
    GetChild<mk::KaxCues>(segment).SetGlobalTimecodeScale(kTimecodeScaleNs);
    headerWritten = true;
  }

  void writeCluster() {
    if (pending.empty()) return;
    if (!headerWritten) {
      startOffsetUs = pendingMin;
      writeHeader();
    }
    std::stable_sort(pending.begin(), pending.end(),
                     [](const Item& a, const Item& b) { return a.tsUs < b.tsUs; });
    auto& cues = GetChild<mk::KaxCues>(segment);
    auto* cluster = new mk::KaxCluster();
    cluster->SetParent(segment);
    cluster->InitTimecode(static_cast<std::uint64_t>(pendingMin - startOffsetUs), kTimecodeScaleNs);
    cluster->EnableChecksum();
    std::vector<std::unique_ptr<mk::KaxBlockBlob>> blobs;
    bool cueDone = false;
    for (Item& item : pending) {
      const Track& tr = tracks[static_cast<std::size_t>(item.track)];
      auto* blob = new mk::KaxBlockBlob(tr.subtitle ? mk::BLOCK_BLOB_NO_SIMPLE
                                                    : mk::BLOCK_BLOB_ALWAYS_SIMPLE);
      blobs.emplace_back(blob);
      cluster->AddBlockBlob(blob);
      blob->SetParent(*cluster);
      if (!blob->IsSimpleBlock()) {
        auto* group = new mk::KaxBlockGroup();
        blob->SetBlockGroup(*group);  // freed with the blob
        group->SetParentTrack(*tr.entry);
        group->SetBlockDuration(kTimecodeScaleNs);  // one sample: 1 us
      }
      auto* buffer =
          new mk::DataBuffer(item.data.data(), static_cast<::uint32>(item.data.size()), nullptr,
                             false);  // freed by the block; data stays in `pending`
      const std::int64_t rel = item.tsUs - startOffsetUs;
      blob->AddFrameAuto(*tr.entry, static_cast<std::uint64_t>(rel) * kTimecodeScaleNs, *buffer,
                         mk::LACING_NONE);
      if (!cueDone && tr.number == 1) {  // at most one cue per cluster, for track 1, >= 1 s apart
        cueDone = true;
        if (lastCueUs < 0 || rel >= lastCueUs + kCueGapUs) {
          lastCueUs = rel;
          cues.AddBlockBlob(*blob);
        }
      }
    }
    cluster->Render(io, cues);
    // The blobs own their blocks; take them out of the cluster's list so that it does not free
    // them too (the SDK's workaround for the same libmatroska behaviour).
    auto& elements = cluster->GetElementList();
    elements.erase(std::remove_if(elements.begin(), elements.end(),
                                  [](ebml::EbmlElement* e) {
                                    const ebml::EbmlId id(*e);
                                    return id == EBML_ID(mk::KaxBlockGroup) ||
                                           id == EBML_ID(mk::KaxSimpleBlock);
                                  }),
                   elements.end());
    delete cluster;
    blobs.clear();
    writtenMaxUs = pendingMax;
    pending.clear();
  }

  Status add(int track, std::int64_t tsUs, const std::uint8_t* data, std::size_t size,
             bool bigEndian16) {
    if (!failure.empty()) return makeError(failure);
    if (closed) return makeError(path + ": writer is closed");
    if (tsUs < writtenMaxUs) {
      return makeError(path + ": timestamp " + std::to_string(tsUs) +
                       " us is older than data already written");
    }
    try {
      if (!pending.empty()) {
        if (tsUs >= pendingMin + kMaxClusterLengthUs) {
          writeCluster();
        } else if (pendingMax - tsUs >= kMaxClusterLengthUs) {
          return makeError(path + ": timestamp " + std::to_string(tsUs) +
                           " us is more than a cluster older than data before it");
        }
      }
      Item item{track, tsUs, std::vector<std::uint8_t>(data, data + size)};
      if (bigEndian16) {
        for (std::size_t i = 0; i + 1 < size; i += 2) std::swap(item.data[i], item.data[i + 1]);
      }
      if (pending.empty()) pendingMin = pendingMax = tsUs;
      pendingMin = std::min(pendingMin, tsUs);
      pendingMax = std::max(pendingMax, tsUs);
      maxTsUs = std::max(maxTsUs, tsUs);
      pending.push_back(std::move(item));
    } catch (const std::exception& e) {
      failure = path + ": " + e.what();
      return makeError(failure);
    }
    return Ok{};
  }

  Status finish() {
    if (closed) return Ok{};
    closed = true;
    if (!failure.empty()) return makeError(failure);
    try {
      writeCluster();
      if (!headerWritten) writeHeader();  // an empty recording still gets a valid header
      auto& cues = GetChild<mk::KaxCues>(segment);
      const bool haveCues = cues.ListSize() > 0;
      if (haveCues) cues.Render(io);
      auto& info = GetChild<mk::KaxInfo>(segment);
      GetChild<mk::KaxDuration>(info).SetValue(static_cast<double>(maxTsUs - startOffsetUs));
      infoVoid.ReplaceWith(info, io, true);
      mk::KaxSeekHead seekHead;
      seekHead.IndexThis(info, segment);
      seekHead.IndexThis(GetChild<mk::KaxTracks>(segment), segment);
      if (calibrationUid != 0) seekHead.IndexThis(GetChild<mk::KaxAttachments>(segment), segment);
      seekHead.IndexThis(GetChild<mk::KaxTags>(segment), segment);
      if (haveCues) seekHead.IndexThis(cues, segment);
      seekVoid.ReplaceWith(seekHead, io, true);
      io.setFilePointer(0, ebml::seek_end);
      const std::uint64_t end = io.getFilePointer();
      const std::uint64_t size = end - segment.GetElementPosition() - segment.HeadSize();
      segment.SetSizeInfinite(true);
      segment.ForceSize(size);
      segment.OverwriteHead(io);
      io.close();
    } catch (const std::exception& e) {
      failure = path + ": " + e.what();
      return makeError(failure);
    }
    return Ok{};
  }
};

MkvWriter::MkvWriter(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}

MkvWriter::~MkvWriter() {
  if (m_impl) (void)m_impl->finish();
}

core::Expected<std::unique_ptr<MkvWriter>> MkvWriter::create(const std::string& path,
                                                             const RecordingSpec& spec) {
  const DeviceConfig& c = spec.config;
  if (c.fps != 5 && c.fps != 15 && c.fps != 30) {
    return makeError(path + ": fps " + std::to_string(c.fps) + " (the Kinect records 5, 15 or 30)");
  }
  if (c.fps == 30 && (c.colorEnabled && c.colorResolution == ColorResolution::R3072p)) {
    return makeError(path + ": 3072P color runs at 15 fps at most");
  }
  if (c.depthEnabled && c.depthMode == DepthMode::PassiveIr) {
    return makeError(path + ": PASSIVE_IR has no depth track; set depthEnabled = false");
  }
  for (const auto& t : spec.customTracks) {
    if (!isValidK4aName(t.name)) {
      return makeError(path + ": custom track name '" + t.name + "' must match [A-Z0-9_-]+");
    }
  }
  const int fd = ::open(path.c_str(), O_CREAT | O_TRUNC | O_RDWR | O_CLOEXEC, 0644);
  if (fd < 0) return makeError(path + ": cannot create: " + std::strerror(errno));
  auto impl = std::make_unique<Impl>(path, fd);
  impl->spec = spec;
  impl->uids = UidSource(spec.uidSeed);
  try {
    if (c.colorEnabled) {
      const auto h = encode(colorBitmapInfo(c));
      impl->color = impl->addTrack(kTrackColor, kTrackVideo, kCodecVfw, h.data(), h.size());
      impl->setVideo(impl->color, colorBitmapInfo(c));
    }
    const auto dh = encode(depthBitmapInfo(c));
    if (c.depthEnabled) {
      impl->depth = impl->addTrack(kTrackDepth, kTrackVideo, kCodecVfw, dh.data(), dh.size());
      impl->setVideo(impl->depth, depthBitmapInfo(c));
    }
    if (c.irEnabled) {
      impl->ir = impl->addTrack(kTrackIr, kTrackVideo, kCodecVfw, dh.data(), dh.size());
      impl->setVideo(impl->ir, depthBitmapInfo(c));
    }
    if (c.imuEnabled) impl->imu = impl->addTrack(kTrackImu, kTrackSubtitle, kCodecImu, nullptr, 0);
    for (const auto& t : spec.customTracks) {
      impl->custom.push_back(impl->addTrack(t.name, kTrackSubtitle, t.codecId,
                                            t.codecPrivate.data(), t.codecPrivate.size()));
    }
  } catch (const std::exception& e) {
    return makeError(path + ": " + e.what());
  }
  return std::unique_ptr<MkvWriter>(new MkvWriter(std::move(impl)));
}

Status MkvWriter::writeCapture(const Capture& cap) {
  Impl& m = *m_impl;
  const DeviceConfig& c = m.spec.config;
  auto check = [&](const ImageView& v, const char* what, std::size_t expected) -> Status {
    if (!v.present()) return makeError(m.path + ": capture has no " + what + " image");
    if (expected != 0 && v.size != expected) {
      return makeError(m.path + ": " + what + " image is " + std::to_string(v.size) +
                       " bytes, the mode needs " + std::to_string(expected));
    }
    if (expected == 0 && v.size > maxColorBytes(c)) {
      return makeError(m.path + ": " + what + " frame of " + std::to_string(v.size) +
                       " bytes is larger than the mode allows");
    }
    return Ok{};
  };
  if (m.color >= 0) {
    if (auto s = check(cap.color, "color", rawColorBytes(c)); !s.ok()) return s;
    if (auto s = m.add(m.color, cap.color.deviceTimestampUs, cap.color.data, cap.color.size, false);
        !s.ok()) {
      return s;
    }
  }
  if (m.depth >= 0) {
    if (auto s = check(cap.depth, "depth", depthBytes(c)); !s.ok()) return s;
    if (auto s = m.add(m.depth, cap.depth.deviceTimestampUs, cap.depth.data, cap.depth.size, true);
        !s.ok()) {
      return s;
    }
  }
  if (m.ir >= 0) {
    if (auto s = check(cap.ir, "IR", depthBytes(c)); !s.ok()) return s;
    if (auto s = m.add(m.ir, cap.ir.deviceTimestampUs, cap.ir.data, cap.ir.size, true); !s.ok()) {
      return s;
    }
  }
  return Ok{};
}

Status MkvWriter::writeImu(const ImuSample& s) {
  if (m_impl->imu < 0) return makeError(m_impl->path + ": the recording has no IMU track");
  const auto b = encode(s);
  return m_impl->add(m_impl->imu, static_cast<std::int64_t>(s.accTimestampNs / 1000), b.data(),
                     b.size(), false);
}

Status MkvWriter::writeCustom(std::size_t customTrack, std::int64_t deviceTimestampUs,
                              std::span<const std::uint8_t> data) {
  if (customTrack >= m_impl->custom.size()) {
    return makeError(m_impl->path + ": no custom track " + std::to_string(customTrack));
  }
  return m_impl->add(m_impl->custom[customTrack], deviceTimestampUs, data.data(), data.size(),
                     false);
}

Status MkvWriter::close() {
  return m_impl->finish();
}

}  // namespace nasion::hal::mkv
