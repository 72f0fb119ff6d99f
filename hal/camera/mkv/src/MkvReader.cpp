// The allocation-free EBML reader for Azure Kinect recordings; see MkvReader.hpp.
#include "nasion/hal/camera/mkv/MkvReader.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>

#include "nasion/hal/camera/mkv/K4aFormat.hpp"

namespace nasion::hal::mkv {

using core::makeError;
using core::Ok;
using core::Status;

namespace {

constexpr std::size_t kCacheBytes = std::size_t{64} * 1024;
constexpr std::uint64_t kMaxMetadataElement = 64ull << 20;  // Tracks, Tags, ...: 64 MiB at most
constexpr std::uint64_t kMaxFrameBytes = 256ull << 20;
// TimecodeScale: k4arecorder writes 1000 (us); Matroska's default is 1'000'000 (ms). Up to one
// second per tick; the block times below are computed with overflow checks all the same.
constexpr std::uint64_t kMaxTimecodeScaleNs = 1'000'000'000;
// Element counts: a recording has 4 or 5 tracks, a few dozen tags and one attachment. Without a
// bound a 3 MB file of tiny tags made `nasion inspect` use 700 MB.
constexpr std::size_t kMaxTracks = 64;
constexpr std::size_t kMaxTags = 4096;
constexpr std::size_t kMaxAttachments = 64;
constexpr std::size_t kMaxSeekEntries = 256;

std::string hexId(std::uint32_t id) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%X", id);
  return buf;
}

bool isLevel1(std::uint32_t id) {
  using namespace id;  // NOLINT(google-build-using-namespace)
  return id == kCluster || id == kCues || id == kTags || id == kAttachments || id == kTracks ||
         id == kInfo || id == kSeekHead || id == kChapters;
}

// The level-1 elements whose first copy is parsed (index into a seen[] array), or -1.
int metadataSlot(std::uint32_t i) {
  return i == id::kInfo          ? 0
         : i == id::kTracks      ? 1
         : i == id::kAttachments ? 2
         : i == id::kTags        ? 3
                                 : -1;
}

std::uint64_t beUint(const std::uint8_t* p, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < n; ++i) v = (v << 8) | p[i];
  return v;
}

}  // namespace

const TagInfo* RecordingInfo::findTag(std::string_view name) const noexcept {
  for (const TagInfo& t : tags) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

int RecordingInfo::customTrackIndex(std::string_view name) const noexcept {
  for (const auto& [n, i] : customTracks) {
    if (n == name) return i;
  }
  return -1;
}

MkvReader::~MkvReader() {
  if (m_fd >= 0) ::close(m_fd);
}

bool MkvReader::readBytes(std::uint64_t pos, void* dst, std::size_t n) noexcept {
  if (pos + n > m_fileSize || pos + n < pos) return false;
  if (n == 0) return true;    // an empty element: dst may be an empty vector's null data()
  if (n > kCacheBytes / 2) {  // large payloads go straight to the destination
    auto* d = static_cast<std::uint8_t*>(dst);
    std::size_t done = 0;
    while (done < n) {
      const ssize_t r = ::pread(m_fd, d + done, n - done, static_cast<off_t>(pos + done));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) return false;
      done += static_cast<std::size_t>(r);
    }
    return true;
  }
  if (pos < m_cacheStart || pos + n > m_cacheStart + m_cacheLen) {
    const std::uint64_t want = std::min<std::uint64_t>(kCacheBytes, m_fileSize - pos);
    std::size_t got = 0;
    while (got < want) {
      const ssize_t r =
          ::pread(m_fd, m_cache.get() + got, want - got, static_cast<off_t>(pos + got));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) break;
      got += static_cast<std::size_t>(r);
    }
    m_cacheStart = pos;
    m_cacheLen = got;
    if (got < n) return false;
  }
  std::memcpy(dst, m_cache.get() + (pos - m_cacheStart), n);
  return true;
}

MkvReader::HeaderStatus MkvReader::readElement(std::uint64_t pos, std::uint64_t parentEnd,
                                               Element& e) noexcept {
  std::uint8_t b[12];
  const std::size_t avail =
      static_cast<std::size_t>(std::min<std::uint64_t>(12, m_fileSize - std::min(pos, m_fileSize)));
  if (avail == 0 || pos >= parentEnd) return HeaderStatus::Eof;
  if (!readBytes(pos, b, avail)) return HeaderStatus::Eof;
  // ID: 1-4 bytes, marker bits kept.
  int idLen = 0;
  for (int i = 0; i < 4; ++i) {
    if (b[0] & (0x80 >> i)) {
      idLen = i + 1;
      break;
    }
  }
  if (idLen == 0 || static_cast<std::size_t>(idLen) >= avail) {
    return idLen == 0 ? HeaderStatus::Bad : HeaderStatus::Eof;
  }
  e.id = static_cast<std::uint32_t>(beUint(b, static_cast<std::size_t>(idLen)));
  // Size: 1-8 bytes, marker stripped; all ones means unknown.
  const std::uint8_t first = b[idLen];
  int sizeLen = 0;
  for (int i = 0; i < 8; ++i) {
    if (first & (0x80 >> i)) {
      sizeLen = i + 1;
      break;
    }
  }
  if (sizeLen == 0) return HeaderStatus::Bad;
  if (static_cast<std::size_t>(idLen) + static_cast<std::size_t>(sizeLen) > avail)
    return HeaderStatus::Eof;
  std::uint64_t size = first & (0xFFu >> sizeLen);
  bool allOnes = size == (0xFFu >> sizeLen);
  for (int i = 1; i < sizeLen; ++i) {
    size = (size << 8) | b[idLen + i];
    allOnes = allOnes && b[idLen + i] == 0xFF;
  }
  e.offset = pos;
  e.dataOffset = pos + static_cast<std::uint64_t>(idLen + sizeLen);
  e.unknownSize = allOnes;
  if (allOnes) {
    e.size = parentEnd > e.dataOffset ? parentEnd - e.dataOffset : 0;
  } else {
    e.size = size;
    if (e.dataOffset + size > parentEnd || e.dataOffset + size < e.dataOffset) {
      return HeaderStatus::Bad;  // overruns its parent (or the file)
    }
  }
  return HeaderStatus::Ok;
}

// Metadata parsing: start-up code, may allocate and returns errors naming the offset.
struct ReaderParsing {
  MkvReader& r;

  core::Error fail(std::uint64_t offset, const std::string& what) {
    return makeError(r.m_info.path + ": offset " + std::to_string(offset) + ": " + what);
  }
  // The file ends before an element it declares does: say so, and where it ends.
  core::Error truncated(std::uint64_t offset, const std::string& what) {
    return makeError(r.m_info.path + ": truncated at offset " + std::to_string(r.m_fileSize) +
                     ": " + what + " at offset " + std::to_string(offset) +
                     " runs past the end of the file");
  }
  // Refuses the (limit+1)th element of a kind.
  Status count(std::size_t have, std::size_t limit, std::uint64_t offset, const char* what) {
    if (have < limit) return Ok{};
    return fail(offset, std::string("more than ") + std::to_string(limit) + " " + what);
  }

  // Iterates the children of e; calls f(child) for each.
  template <class F>
  Status children(const MkvReader::Element& e, const char* name, F&& f) {
    std::uint64_t pos = e.dataOffset;
    const std::uint64_t end = e.end();
    while (pos < end) {
      MkvReader::Element c;
      const auto st = r.readElement(pos, end, c);
      if (st != MkvReader::HeaderStatus::Ok) {
        return fail(pos, std::string("damaged element inside ") + name);
      }
      if (c.unknownSize) return fail(pos, std::string("element of unknown size inside ") + name);
      if (Status s = f(c); !s.ok()) return s;
      pos = c.end();
    }
    return Ok{};
  }

  core::Expected<std::uint64_t> uint(const MkvReader::Element& e) {
    if (e.size > 8)
      return fail(e.offset, "unsigned integer of " + std::to_string(e.size) + " bytes");
    std::uint8_t b[8];
    if (!r.readBytes(e.dataOffset, b, e.size)) return fail(e.offset, "unreadable integer");
    return beUint(b, e.size);
  }

  core::Expected<double> flt(const MkvReader::Element& e) {
    std::uint8_t b[8];
    if ((e.size != 4 && e.size != 8) || !r.readBytes(e.dataOffset, b, e.size)) {
      return fail(e.offset, "float of " + std::to_string(e.size) + " bytes");
    }
    if (e.size == 4) {
      const auto u = static_cast<std::uint32_t>(beUint(b, 4));
      float f;
      std::memcpy(&f, &u, 4);
      return static_cast<double>(f);
    }
    const std::uint64_t u = beUint(b, 8);
    double d;
    std::memcpy(&d, &u, 8);
    return d;
  }

  core::Expected<std::string> str(const MkvReader::Element& e) {
    if (e.size > kMaxMetadataElement) return fail(e.offset, "string too long");
    std::string s(e.size, '\0');
    if (!r.readBytes(e.dataOffset, s.data(), e.size)) return fail(e.offset, "unreadable string");
    while (!s.empty() && s.back() == '\0') s.pop_back();  // EBML strings may be NUL-padded
    return s;
  }

  // The EBML header: DocType matroska, DocTypeReadVersion at most 2 (what the SDK reads).
  Status ebmlHeader(const MkvReader::Element& head) {
    std::string docType;
    std::uint64_t readVersion = 1;
    Status s = children(head, "EBML header", [&](const MkvReader::Element& c) -> Status {
      if (c.id == id::kDocType) {
        auto v = str(c);
        if (!v.ok()) return v.error();
        docType = *v;
      } else if (c.id == id::kDocTypeReadVersion) {
        auto v = uint(c);
        if (!v.ok()) return v.error();
        readVersion = *v;
      }
      return Ok{};
    });
    if (!s.ok()) return s;
    if (docType != "matroska")
      return fail(head.offset, "DocType is '" + docType + "', not matroska");
    if (readVersion > 2) {
      return fail(head.offset, "DocTypeReadVersion " + std::to_string(readVersion) + " > 2");
    }
    return Ok{};
  }

  // A SeekHead: the file offsets of the metadata elements it points to (Info, Tracks, Attachments,
  // Tags), which may lie past the first cluster.
  Status seekHead(const MkvReader::Element& e, std::vector<std::uint64_t>& seekTargets) {
    return children(e, "SeekHead", [&](const MkvReader::Element& seek) -> Status {
      if (seek.id != 0x4DBB) return Ok{};
      std::uint32_t target = 0;
      std::uint64_t where = 0;
      Status cs = children(seek, "Seek", [&](const MkvReader::Element& f) -> Status {
        if (f.id == 0x53AB && f.size <= 4) {  // SeekID
          std::uint8_t b[4];
          if (!r.readBytes(f.dataOffset, b, f.size)) return fail(f.offset, "unreadable SeekID");
          target = static_cast<std::uint32_t>(beUint(b, f.size));
        } else if (f.id == 0x53AC) {  // SeekPosition
          auto v = uint(f);
          if (!v.ok()) return v.error();
          where = *v;
        }
        return Ok{};
      });
      if (!cs.ok()) return cs;
      if (metadataSlot(target) < 0) return Ok{};
      if (Status c = count(seekTargets.size(), kMaxSeekEntries, seek.offset, "Seek entries");
          !c.ok())
        return c;
      if (where > r.m_fileSize) return Ok{};  // a stale entry: skipped below as well
      seekTargets.push_back(r.m_segmentData + where);
      return Ok{};
    });
  }

  Status info(const MkvReader::Element& e) {
    return children(e, "Info", [&](const MkvReader::Element& c) -> Status {
      if (c.id == id::kTimecodeScale) {
        auto v = uint(c);
        if (!v.ok()) return v.error();
        if (*v == 0 || *v > kMaxTimecodeScaleNs) {
          return fail(c.offset, "TimecodeScale " + std::to_string(*v) + " ns is outside 1.." +
                                    std::to_string(kMaxTimecodeScaleNs));
        }
        r.m_timecodeScaleNs = *v;
      } else if (c.id == id::kDuration) {
        auto v = flt(c);
        if (!v.ok()) return v.error();
        r.m_info.durationUs = *v;
      }
      return Ok{};
    });
  }

  Status video(const MkvReader::Element& c, TrackInfo& t) {
    return children(c, "Video", [&](const MkvReader::Element& v) -> Status {
      if (v.id != id::kPixelWidth && v.id != id::kPixelHeight) return Ok{};
      auto n = uint(v);
      if (!n.ok()) return n.error();
      if (*n > 65536) return fail(v.offset, "pixel size " + std::to_string(*n));
      (v.id == id::kPixelWidth ? t.pixelWidth : t.pixelHeight) = static_cast<int>(*n);
      return Ok{};
    });
  }

  Status trackEntryField(const MkvReader::Element& c, TrackInfo& t) {
    switch (c.id) {
      case id::kTrackNumber:
      case id::kTrackUid:
      case id::kTrackType:
      case id::kDefaultDuration: {
        auto v = uint(c);
        if (!v.ok()) return v.error();
        if (c.id == id::kTrackNumber) t.number = *v;
        if (c.id == id::kTrackUid) t.uid = *v;
        if (c.id == id::kTrackType) t.type = static_cast<std::uint8_t>(*v);
        if (c.id == id::kDefaultDuration) t.defaultDurationNs = *v;
        return Ok{};
      }
      case id::kTrackName:
      case id::kCodecId: {
        auto v = str(c);
        if (!v.ok()) return v.error();
        (c.id == id::kTrackName ? t.name : t.codecId) = *v;
        return Ok{};
      }
      case id::kCodecPrivate: {
        if (c.size > 1 << 20) return fail(c.offset, "CodecPrivate too large");
        t.codecPrivate.resize(c.size);
        if (!r.readBytes(c.dataOffset, t.codecPrivate.data(), c.size)) {
          return fail(c.offset, "unreadable CodecPrivate");
        }
        return Ok{};
      }
      case id::kVideo:
        return video(c, t);
      default:
        return Ok{};
    }
  }

  Status tracks(const MkvReader::Element& e) {
    return children(e, "Tracks", [&](const MkvReader::Element& te) -> Status {
      if (te.id != id::kTrackEntry) return Ok{};
      if (Status c = count(r.m_info.tracks.size(), kMaxTracks, te.offset, "tracks"); !c.ok())
        return c;
      TrackInfo t;
      Status s = children(te, "TrackEntry",
                          [&](const MkvReader::Element& c) { return trackEntryField(c, t); });
      if (!s.ok()) return s;
      if (t.number == 0) return fail(te.offset, "TrackEntry without TrackNumber");
      r.m_info.tracks.push_back(std::move(t));
      return Ok{};
    });
  }

  Status targets(const MkvReader::Element& c, TagInfo& target) {
    return children(c, "Targets", [&](const MkvReader::Element& t) -> Status {
      if (t.id == id::kTargetType) {
        auto v = str(t);
        if (!v.ok()) return v.error();
        target.targetType = *v;
      } else if (t.id == id::kTagTrackUid || t.id == id::kTagAttachmentUid) {
        auto v = uint(t);
        if (!v.ok()) return v.error();
        (t.id == id::kTagTrackUid ? target.trackUid : target.attachmentUid) = *v;
      }
      return Ok{};
    });
  }

  Status simpleTag(const MkvReader::Element& c, TagInfo& one) {
    return children(c, "SimpleTag", [&](const MkvReader::Element& t) -> Status {
      if (t.id != id::kTagName && t.id != id::kTagString) return Ok{};
      auto v = str(t);
      if (!v.ok()) return v.error();
      (t.id == id::kTagName ? one.name : one.value) = *v;
      return Ok{};
    });
  }

  // One Tag: its SimpleTags, each given the Tag's target (whole file, a track or an attachment).
  Status tagElement(const MkvReader::Element& tg) {
    TagInfo target;
    std::vector<TagInfo> simple;
    Status s = children(tg, "Tag", [&](const MkvReader::Element& c) -> Status {
      if (c.id == id::kTargets) return targets(c, target);
      if (c.id == id::kSimpleTag) {
        if (Status n = count(r.m_info.tags.size() + simple.size(), kMaxTags, c.offset, "tags");
            !n.ok())
          return n;
        TagInfo one;
        if (Status ss = simpleTag(c, one); !ss.ok()) return ss;
        simple.push_back(std::move(one));
      }
      return Ok{};
    });
    if (!s.ok()) return s;
    for (TagInfo& one : simple) {
      one.targetType = target.targetType;
      one.trackUid = target.trackUid;
      one.attachmentUid = target.attachmentUid;
      r.m_info.tags.push_back(std::move(one));
    }
    return Ok{};
  }

  Status tags(const MkvReader::Element& e) {
    return children(e, "Tags", [&](const MkvReader::Element& tg) -> Status {
      if (tg.id != id::kTag) return Ok{};
      return tagElement(tg);
    });
  }

  // Attachments: names, types and where the data lies (read later, only the calibration).
  Status attachments(const MkvReader::Element& e) {
    return children(e, "Attachments", [&](const MkvReader::Element& af) -> Status {
      if (af.id != id::kAttachedFile) return Ok{};
      if (Status n = count(r.m_info.attachments.size(), kMaxAttachments, af.offset, "attachments");
          !n.ok())
        return n;
      AttachmentInfo a;
      Status s = children(af, "AttachedFile", [&](const MkvReader::Element& c) -> Status {
        if (c.id == id::kFileName || c.id == id::kFileMime) {
          auto v = str(c);
          if (!v.ok()) return v.error();
          (c.id == id::kFileName ? a.fileName : a.mimeType) = *v;
        } else if (c.id == id::kFileUid) {
          auto v = uint(c);
          if (!v.ok()) return v.error();
          a.uid = *v;
        } else if (c.id == id::kFileData) {
          a.dataOffset = c.dataOffset;
          a.dataSize = c.size;
        }
        return Ok{};
      });
      if (!s.ok()) return s;
      r.m_info.attachments.push_back(std::move(a));
      return Ok{};
    });
  }

  // The calibration: the attachment the K4A_CALIBRATION_FILE tag targets, else the one named
  // calibration.json; none is not an error here (RecordedSource decides whether it needs one).
  Status calibration() {
    RecordingInfo& in = r.m_info;
    const AttachmentInfo* cal = nullptr;
    if (const TagInfo* t = in.findTag(tag::kCalibrationFile);
        t != nullptr && t->targetType == "ATTACHMENT") {
      for (const auto& a : in.attachments) {
        if (a.uid == t->attachmentUid) cal = &a;
      }
    }
    for (const auto& a : in.attachments) {
      if (cal == nullptr && a.fileName == kCalibrationFileName) cal = &a;
    }
    if (cal == nullptr) return Ok{};
    if (cal->dataSize > kMaxMetadataElement)
      return fail(cal->dataOffset, "calibration.json too large");
    in.calibrationJson.resize(cal->dataSize);
    if (!r.readBytes(cal->dataOffset, in.calibrationJson.data(), cal->dataSize)) {
      return fail(cal->dataOffset, "calibration.json attachment is cut off");
    }
    while (!in.calibrationJson.empty() && in.calibrationJson.back() == '\0')
      in.calibrationJson.pop_back();
    return Ok{};
  }
};

Status MkvReader::parseHeader() {
  ReaderParsing p{*this};
  Element head;
  const HeaderStatus hs = readElement(0, ~std::uint64_t{0}, head);
  if (hs != HeaderStatus::Ok || head.id != id::kEbml) {
    return p.fail(0, "not a Matroska file (no EBML header)");
  }
  if (head.end() > m_fileSize) return p.truncated(0, "the EBML header");
  if (Status s = p.ebmlHeader(head); !s.ok()) return s;
  Element seg;
  std::uint64_t pos = head.end();
  // Skip Void/CRC between the header and the Segment.
  for (;;) {
    // The Segment may claim more bytes than the file has (a cut file): read what there is.
    const auto st = readElement(pos, ~std::uint64_t{0}, seg);
    if (st == HeaderStatus::Eof && pos + 12 > m_fileSize)
      return p.truncated(pos, "the Segment after the EBML header");
    if (st != HeaderStatus::Ok) return p.fail(pos, "no Segment after the EBML header");
    if (seg.id == id::kSegment) break;
    if (seg.id != id::kVoid && seg.id != id::kCrc32) {
      return p.fail(pos, "expected the Segment, found element " + hexId(seg.id));
    }
    pos = seg.end();
  }
  m_segmentData = seg.dataOffset;
  // Size 0 is what some writers leave when they die before finalising (libmatroska 1.7 without
  // SetSizeInfinite): treat it, like an unknown size, as "to the end of the file", as FFmpeg does.
  m_info.segmentSizeKnown = !seg.unknownSize && seg.size != 0;
  m_segmentEnd = m_info.segmentSizeKnown ? std::min(seg.end(), m_fileSize) : m_fileSize;

  // Level-1 elements up to the first cluster; then those the SeekHead points to past it.
  std::vector<std::uint64_t> seekTargets;
  bool seen[4] = {false, false, false, false};  // Info, Tracks, Attachments, Tags
  pos = m_segmentData;
  while (pos < m_segmentEnd) {
    Element e;
    // Against the Segment's declared end: an element that passes the file's end is a cut file.
    const std::uint64_t declaredEnd = m_info.segmentSizeKnown ? seg.end() : ~std::uint64_t{0};
    const auto st = readElement(pos, declaredEnd, e);
    if (st == HeaderStatus::Eof) {
      if (pos < m_segmentEnd && pos + 12 > m_fileSize)
        return p.truncated(pos, "a top-level element's header");
      break;
    }
    if (st == HeaderStatus::Bad) return p.fail(pos, "damaged top-level element");
    if (e.id != id::kCluster && !e.unknownSize && e.end() > m_fileSize) {
      return p.truncated(pos, "top-level element " + hexId(e.id) + " before the first Cluster");
    }
    if (e.id == id::kCluster) {
      m_firstCluster = e.offset;
      break;
    }
    if (e.unknownSize) return p.fail(pos, "top-level element " + hexId(e.id) + " of unknown size");
    if (e.id == id::kSeekHead) {
      if (Status s = p.seekHead(e, seekTargets); !s.ok()) return s;
    } else if (metadataSlot(e.id) >= 0 && !seen[metadataSlot(e.id)]) {
      if (Status s = parseLevel1(e); !s.ok()) return s;
      seen[metadataSlot(e.id)] = true;
    }
    pos = e.end();
  }
  if (m_firstCluster == 0) {
    if (m_info.segmentSizeKnown && seg.end() > m_fileSize)
      return p.truncated(m_segmentData, "the Segment (no Cluster before the end)");
    return p.fail(pos, "the recording contains no frames (no Cluster)");
  }
  for (std::uint64_t t : seekTargets) {
    Element e;
    if (t >= m_segmentEnd || readElement(t, m_segmentEnd, e) != HeaderStatus::Ok ||
        metadataSlot(e.id) < 0 || e.unknownSize) {
      continue;  // a stale SeekHead entry (e.g. a writer that died) is not fatal
    }
    if (!seen[metadataSlot(e.id)]) {
      if (Status s = parseLevel1(e); !s.ok()) return s;
      seen[metadataSlot(e.id)] = true;
    }
  }
  if (!seen[1]) return p.fail(m_segmentData, "no Tracks element");
  return interpret();
}

Status MkvReader::parseLevel1(const Element& e) {
  ReaderParsing p{*this};
  if (e.size > kMaxMetadataElement) {  // Attachments too: only the calibration is read
    return p.fail(e.offset, "element " + hexId(e.id) + " of " + std::to_string(e.size) + " bytes");
  }
  switch (e.id) {
    case id::kInfo:
      return p.info(e);
    case id::kTracks:
      return p.tracks(e);
    case id::kTags:
      return p.tags(e);
    case id::kAttachments:
      return p.attachments(e);
    default:
      return Ok{};
  }
}

namespace {

core::Expected<std::int64_t> parseInt(const RecordingInfo& info, const TagInfo& t) {
  std::int64_t v = 0;
  const char* b = t.value.data();
  const char* e = b + t.value.size();
  const auto [ptr, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || ptr != e) {
    return makeError(info.path + ": tag " + t.name + " contains invalid value '" + t.value + "'");
  }
  return v;
}

// The track a K4A_*_TRACK tag names (by the UID it targets, else the UID in its value), else the
// first track with one of the SDK's default names; -1 if none.
int findTrack(const RecordingInfo& in, std::string_view tagName,
              std::initializer_list<std::string_view> names) {
  if (const TagInfo* t = in.findTag(tagName)) {
    std::uint64_t uid = t->targetType == "TRACK" ? t->trackUid : 0;
    if (uid == 0) std::from_chars(t->value.data(), t->value.data() + t->value.size(), uid);
    for (std::size_t i = 0; i < in.tracks.size(); ++i) {
      if (uid != 0 && in.tracks[i].uid == uid) return static_cast<int>(i);
    }
  }
  for (std::size_t i = 0; i < in.tracks.size(); ++i) {
    for (auto n : names) {
      if (in.tracks[i].name == n) return static_cast<int>(i);
    }
  }
  return -1;
}

// Color, depth, IR and IMU tracks, and every K4A_CUSTOM_TRACK_<name>.
void locateTracks(RecordingInfo& in) {
  in.colorTrack = findTrack(in, tag::kColorTrack, {kTrackColor});
  in.depthTrack = findTrack(in, tag::kDepthTrack, {kTrackDepth});
  in.irTrack = findTrack(in, tag::kIrTrack, {kTrackIr, kTrackIrLegacy});
  in.imuTrack = findTrack(in, tag::kImuTrack, {kTrackImu});
  for (const TagInfo& t : in.tags) {
    if (t.name.rfind(kCustomTrackTagPrefix, 0) != 0) continue;
    std::uint64_t uid = t.trackUid;
    if (uid == 0) std::from_chars(t.value.data(), t.value.data() + t.value.size(), uid);
    for (std::size_t i = 0; i < in.tracks.size(); ++i) {
      if (in.tracks[i].uid == uid) {
        in.customTracks.emplace_back(t.name.substr(kCustomTrackTagPrefix.size()),
                                     static_cast<int>(i));
      }
    }
  }
}

// The SDK reader's checks shared by every video track: a V_MS/VFW/FOURCC video track with a
// BITMAPINFOHEADER and a DefaultDuration equal to the other video tracks'.
struct VideoTracks {
  const RecordingInfo& in;
  std::uint64_t frameDurationNs = 0;  // 0 until the first video track

  core::Expected<BitmapInfoHeader> check(int index, const char* what) {
    const TrackInfo& t = in.tracks[static_cast<std::size_t>(index)];
    const std::string where = std::string(what) + " track '" + t.name + "'";
    if (t.type != kTrackVideo) return makeError(in.path + ": " + where + " is not a video track");
    if (t.codecId != kCodecVfw) {
      return makeError(in.path + ": " + where + ": unsupported CodecID '" + t.codecId + "'");
    }
    const auto h = decodeBitmapInfoHeader(t.codecPrivate.data(), t.codecPrivate.size());
    if (!h) {
      return makeError(in.path + ": " + where + ": CodecPrivate is " +
                       std::to_string(t.codecPrivate.size()) +
                       " bytes, expected a 40-byte BITMAPINFOHEADER");
    }
    if (t.defaultDurationNs == 0) return makeError(in.path + ": " + where + ": no DefaultDuration");
    if (frameDurationNs != 0 && frameDurationNs != t.defaultDurationNs) {
      return makeError(in.path + ": track frame durations differ (" +
                       std::to_string(frameDurationNs) + " ns and " +
                       std::to_string(t.defaultDurationNs) + " ns)");
    }
    frameDurationNs = t.defaultDurationNs;
    return *h;
  }
};

// The color track's format (from its FOURCC) and resolution (from its size).
Status interpretColor(RecordingInfo& in, VideoTracks& video) {
  DeviceConfig& c = in.config;
  c.colorEnabled = in.colorTrack >= 0;
  if (!c.colorEnabled) return Ok{};
  auto h = video.check(in.colorTrack, "COLOR");
  if (!h.ok()) return h.error();
  const auto fmt = colorFormatFromFourcc(h->compression);
  if (!fmt) {
    return makeError(in.path + ": COLOR track: unsupported FOURCC 0x" +
                     hexId(h->compression).substr(2));
  }
  c.colorFormat = *fmt;
  const TrackInfo& t = in.tracks[static_cast<std::size_t>(in.colorTrack)];
  const auto res = colorResolutionFromSize(t.pixelWidth, t.pixelHeight);
  if (!res) {
    return makeError(in.path + ": COLOR track: " + std::to_string(t.pixelWidth) + "x" +
                     std::to_string(t.pixelHeight) + " is not an Azure Kinect color resolution");
  }
  c.colorResolution = *res;
  return Ok{};
}

// The depth mode (K4A_DEPTH_MODE), and depth and IR tracks in b16g of the mode's size.
Status interpretDepthAndIr(RecordingInfo& in, VideoTracks& video) {
  DeviceConfig& c = in.config;
  c.depthEnabled = in.depthTrack >= 0;
  c.irEnabled = in.irTrack >= 0;
  if (!c.depthEnabled && !c.irEnabled) return Ok{};
  const TagInfo* mode = in.findTag(tag::kDepthMode);
  if (mode == nullptr) return makeError(in.path + ": K4A_DEPTH_MODE tag is missing");
  const auto m = depthModeFromString(mode->value);
  if (!m) return makeError(in.path + ": unsupported depth mode '" + mode->value + "'");
  c.depthMode = *m;
  const auto want = core::imageSize(*m);
  for (int idx : {in.depthTrack, in.irTrack}) {
    if (idx < 0) continue;
    const char* what = idx == in.depthTrack ? "DEPTH" : "IR";
    auto h = video.check(idx, what);
    if (!h.ok()) return h.error();
    const TrackInfo& t = in.tracks[static_cast<std::size_t>(idx)];
    if (h->compression != kFourccB16g) {
      return makeError(in.path + ": " + what + " track: FOURCC 0x" +
                       hexId(h->compression).substr(2) + ", expected b16g");
    }
    if (t.pixelWidth != want.width || t.pixelHeight != want.height) {
      return makeError(in.path + ": " + what + " track is " + std::to_string(t.pixelWidth) + "x" +
                       std::to_string(t.pixelHeight) + ", depth mode " + mode->value + " needs " +
                       std::to_string(want.width) + "x" + std::to_string(want.height));
    }
  }
  return Ok{};
}

// The frame rate from the video tracks' common DefaultDuration: 5, 15 or 30 fps.
Status interpretFrameRate(RecordingInfo& in, std::uint64_t frameDurationNs) {
  if (frameDurationNs == 0) {
    in.config.fps = 30;  // no video track: the SDK's default
    return Ok{};
  }
  const std::uint64_t fps = 1'000'000'000ULL / frameDurationNs;
  if (fps != 5 && fps != 15 && fps != 30) {
    return makeError(in.path + ": unsupported frame period " + std::to_string(frameDurationNs) +
                     " ns (" + std::to_string(fps) + " fps; the Kinect records 5, 15 or 30)");
  }
  in.config.fps = static_cast<int>(fps);
  return Ok{};
}

// Timing and sync tags (delays, start offset, wired sync mode), the IMU track, device facts.
Status interpretDeviceTags(RecordingInfo& in) {
  DeviceConfig& c = in.config;
  auto intTag = [&](std::string_view name, std::int64_t& out) -> Status {
    if (const TagInfo* t = in.findTag(name)) {
      auto v = parseInt(in, *t);
      if (!v.ok()) return v.error();
      out = *v;
    }
    return Ok{};
  };
  std::int64_t depthDelayNs = 0, subDelayNs = 0, startNs = 0;
  if (Status s = intTag(tag::kDepthDelayNs, depthDelayNs); !s.ok()) return s;
  if (Status s = intTag(tag::kSubordinateDelayNs, subDelayNs); !s.ok()) return s;
  if (Status s = intTag(tag::kStartOffsetNs, startNs); !s.ok()) return s;
  c.depthDelayOffColorUs = depthDelayNs / 1000;
  c.subordinateDelayOffMasterUs = subDelayNs / 1000;
  in.startOffsetUs = startNs / 1000;
  if (const TagInfo* t = in.findTag(tag::kWiredSyncMode)) {
    const auto m = syncModeFromString(t->value);
    if (!m) return makeError(in.path + ": unsupported wired sync mode '" + t->value + "'");
    c.syncMode = *m;
  }
  c.imuEnabled = in.imuTrack >= 0;
  if (c.imuEnabled && in.tracks[static_cast<std::size_t>(in.imuTrack)].type != kTrackSubtitle) {
    return makeError(in.path + ": IMU track is not a subtitle track");
  }
  if (const TagInfo* t = in.findTag(tag::kSerial)) in.device.serial = t->value;
  if (const TagInfo* t = in.findTag(tag::kColorFirmware)) in.device.colorFirmware = t->value;
  if (const TagInfo* t = in.findTag(tag::kDepthFirmware)) in.device.depthFirmware = t->value;
  return Ok{};
}

}  // namespace

// From the parsed tracks, tags and attachments to the recording's configuration, applying the
// SDK reader's checks in its order; the first failure is the error.
Status MkvReader::interpret() {
  locateTracks(m_info);
  VideoTracks video{m_info};
  if (Status s = interpretColor(m_info, video); !s.ok()) return s;
  if (Status s = interpretDepthAndIr(m_info, video); !s.ok()) return s;
  if (Status s = interpretFrameRate(m_info, video.frameDurationNs); !s.ok()) return s;
  if (Status s = interpretDeviceTags(m_info); !s.ok()) return s;
  return ReaderParsing{*this}.calibration();
}

core::Expected<std::unique_ptr<MkvReader>> MkvReader::open(const std::string& path) {
  std::unique_ptr<MkvReader> r(new MkvReader());
  r->m_info.path = path;
  r->m_fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (r->m_fd < 0) return makeError(path + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(r->m_fd, &st) != 0) return makeError(path + ": cannot stat: " + std::strerror(errno));
  r->m_fileSize = static_cast<std::uint64_t>(st.st_size);
  r->m_cache.reset(new std::uint8_t[kCacheBytes]);
  if (Status s = r->parseHeader(); !s.ok()) return s.error();
  r->rewind();
  return r;
}

void MkvReader::rewind() noexcept {
  m_pos = m_firstCluster;
  m_inCluster = false;
  m_ended = false;
}

BlockStatus MkvReader::corrupt(std::uint64_t offset, const char* what) noexcept {
  try {
    m_error = m_info.path + ": offset " + std::to_string(offset) + ": " + what;
  } catch (...) {
  }
  return BlockStatus::Corrupt;
}

void MkvReader::truncatedAt(std::uint64_t offset, const char* what) noexcept {
  try {
    m_error = m_info.path + ": truncated at offset " + std::to_string(m_fileSize) + ": " + what +
              " at offset " + std::to_string(offset) + " runs past the end of the file";
  } catch (...) {
  }
}

BlockStatus MkvReader::parseBlock(const Element& block, std::uint64_t elementOffset,
                                  BlockRef& out) noexcept {
  std::uint8_t b[12];
  const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(sizeof b, block.size));
  if (n < 4 || !readBytes(block.dataOffset, b, n)) return corrupt(block.offset, "block too short");
  int len = 0;
  for (int i = 0; i < 8; ++i) {
    if (b[0] & (0x80 >> i)) {
      len = i + 1;
      break;
    }
  }
  if (len == 0 || static_cast<std::size_t>(len) + 3 > n)
    return corrupt(block.offset, "bad block track number");
  std::uint64_t track = b[0] & (0xFFu >> len);
  for (int i = 1; i < len; ++i) track = (track << 8) | b[i];
  const auto rel = static_cast<std::int16_t>((b[len] << 8) | b[len + 1]);
  const std::uint8_t flags = b[len + 2];
  std::uint64_t header = static_cast<std::uint64_t>(len) + 3;
  std::uint32_t frames = 1;
  const int lacing = (flags >> 1) & 3;
  if (lacing != 0) {
    if (header >= block.size) return corrupt(block.offset, "laced block without frame count");
    frames = static_cast<std::uint32_t>(b[header]) + 1;
    header += 1;
    if (lacing != 2)
      return corrupt(block.offset, "Xiph/EBML lacing is not used by Azure Kinect recordings");
  }
  const std::uint64_t payload = block.size - header;
  if (payload == 0 || payload % frames != 0 || payload / frames > kMaxFrameBytes) {
    return corrupt(block.offset, "block payload does not split into its frames");
  }
  if (!m_haveClusterTime) return corrupt(block.offset, "block before the ClusterTimecode");
  out.track = -1;
  for (std::size_t i = 0; i < m_info.tracks.size(); ++i) {
    if (m_info.tracks[i].number == track) out.track = static_cast<int>(i);
  }
  // cluster time + block time, in TimecodeScale ticks, to us: every step checked (a 64-bit
  // ClusterTimecode times a scale overflows int64).
  std::int64_t ns = 0, us = 0;
  if (m_clusterTime > static_cast<std::uint64_t>(INT64_MAX) - 32768 ||
      __builtin_mul_overflow(static_cast<std::int64_t>(m_clusterTime) + rel,
                             static_cast<std::int64_t>(m_timecodeScaleNs), &ns) ||
      __builtin_add_overflow(ns / 1000, m_info.startOffsetUs, &us)) {
    return corrupt(block.offset, "block timestamp overflows 64 bits");
  }
  out.deviceTimestampUs = us;
  out.payloadOffset = block.dataOffset + header;
  out.payloadSize = static_cast<std::uint32_t>(payload);
  out.frameCount = frames;
  out.frameSize = static_cast<std::uint32_t>(payload / frames);
  out.elementOffset = elementOffset;
  return BlockStatus::Ok;
}

BlockStatus MkvReader::nextBlock(BlockRef& out) noexcept {
  while (!m_ended) {
    if (!m_inCluster) {
      if (m_pos >= m_segmentEnd || m_pos >= m_fileSize) {
        m_ended = true;
        break;
      }
      Element e;
      const auto st = readElement(m_pos, std::max(m_segmentEnd, m_pos), e);
      if (st == HeaderStatus::Eof) {
        m_ended = true;
        break;
      }
      if (st == HeaderStatus::Bad && e.id != id::kCluster) {
        // An element that overruns the file: the recording was cut here (or damaged: garbage
        // where an element should start). Either way nothing after it can be found.
        m_ended = true;
        if (e.offset == m_pos && e.dataOffset <= m_fileSize && e.size > m_fileSize - e.dataOffset)
          truncatedAt(m_pos, "a top-level element");  // the message
        else
          (void)corrupt(m_pos, "damaged top-level element: the rest of the file is skipped");
        return BlockStatus::Truncated;
      }
      if (e.id == id::kCluster || st == HeaderStatus::Bad) {
        m_inCluster = true;
        m_haveClusterTime = false;
        m_clusterUnknownSize = e.unknownSize;
        m_clusterTruncated = st == HeaderStatus::Bad || e.end() > m_fileSize;
        m_clusterEnd = std::min(st == HeaderStatus::Bad ? m_fileSize : e.end(), m_fileSize);
        m_clusterStart = m_pos;
        m_pos = e.dataOffset;
        continue;
      }
      m_pos = e.end();
      continue;
    }
    if (m_pos >= m_clusterEnd) {
      m_inCluster = false;
      if (m_clusterTruncated) {
        m_ended = true;
        truncatedAt(m_clusterStart, "the file ends inside a cluster: the cluster");
        return BlockStatus::Truncated;
      }
      continue;
    }
    Element e;
    const auto st = readElement(m_pos, m_clusterEnd, e);
    if (st != HeaderStatus::Ok || e.unknownSize) {
      const std::uint64_t at = m_pos;
      m_pos = m_clusterEnd;              // skip the rest of this cluster
      if (m_clusterTruncated) continue;  // reported as Truncated when leaving the cluster
      return corrupt(at, "damaged element inside a cluster; rest of the cluster skipped");
    }
    if (m_clusterUnknownSize && isLevel1(e.id)) {  // an unknown-size cluster ends here
      m_inCluster = false;
      continue;
    }
    m_pos = e.end();
    switch (e.id) {
      case id::kClusterTimecode: {
        std::uint8_t b[8];
        if (e.size > 8 || !readBytes(e.dataOffset, b, e.size)) {
          return corrupt(e.offset, "bad ClusterTimecode");
        }
        m_clusterTime = beUint(b, e.size);
        m_haveClusterTime = true;
        break;
      }
      case id::kSimpleBlock:
        return parseBlock(e, e.offset, out);
      case id::kBlockGroup: {
        std::uint64_t p = e.dataOffset;
        while (p < e.end()) {
          Element c;
          if (readElement(p, e.end(), c) != HeaderStatus::Ok || c.unknownSize) {
            return corrupt(p, "damaged element inside a BlockGroup");
          }
          if (c.id == id::kBlock) return parseBlock(c, e.offset, out);
          p = c.end();
        }
        return corrupt(e.offset, "BlockGroup without a Block");
      }
      default:
        break;  // CRC-32, Void, Position, PrevSize, ...
    }
  }
  return BlockStatus::End;
}

bool MkvReader::readFrame(const BlockRef& b, std::uint32_t index, std::uint8_t* dst,
                          std::size_t capacity) noexcept {
  if (index >= b.frameCount || b.frameSize > capacity) return false;
  return readBytes(b.payloadOffset + static_cast<std::uint64_t>(index) * b.frameSize, dst,
                   b.frameSize);
}

}  // namespace nasion::hal::mkv
