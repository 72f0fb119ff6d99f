// Reads Azure Kinect recordings (k4arecorder's Matroska layout; see K4aFormat.hpp).
//
// This is a bounded EBML parser of our own rather than libmatroska's reader, because playback
// must (1) not allocate per capture: libmatroska allocates an object per element and a buffer per
// block; (2) name the byte offset and element of every defect; (3) read files whose writer died:
// unknown Segment size, a cluster cut in the middle; and (4) survive a fuzzer. Everything is read
// with pread into a fixed cache allocated at open(). The writer (MkvWriter) uses libmatroska, so
// the two are checked against each other, and against FFmpeg, by the tests.
//
// open() applies the SDK reader's checks (matroska_read.cpp): DocType, CodecID V_MS/VFW/FOURCC,
// 40-byte BITMAPINFOHEADER with a known FOURCC, frame rate 5/15/30 and equal on every video
// track, depth and IR sizes matching K4A_DEPTH_MODE, numeric tags that parse.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "nasion/hal/camera/Camera.hpp"
#include "nasion/tracking/core/Expected.hpp"

namespace nasion::hal::mkv {

struct TrackInfo {
  std::uint64_t number = 0;
  std::uint64_t uid = 0;
  std::uint8_t type = 0;  // 1 video, 0x11 subtitle
  std::string name;
  std::string codecId;
  std::vector<std::uint8_t> codecPrivate;
  std::uint64_t defaultDurationNs = 0;
  int pixelWidth = 0;
  int pixelHeight = 0;
};

struct TagInfo {
  std::string name;
  std::string value;
  std::string targetType;  // "TRACK", "ATTACHMENT" or empty (whole file)
  std::uint64_t trackUid = 0;
  std::uint64_t attachmentUid = 0;
};

struct AttachmentInfo {
  std::string fileName;
  std::string mimeType;
  std::uint64_t uid = 0;
  std::uint64_t dataOffset = 0;  // file offset of the data
  std::uint64_t dataSize = 0;
};

struct RecordingInfo {
  std::string path;
  DeviceConfig config;
  DeviceInfo device;
  std::string calibrationJson;     // empty when the file has no calibration attachment
  std::int64_t startOffsetUs = 0;  // K4A_START_OFFSET_NS / 1000
  double durationUs = 0.0;         // Info.Duration (0 if absent, e.g. the writer died)
  std::vector<TrackInfo> tracks;
  std::vector<TagInfo> tags;
  std::vector<AttachmentInfo> attachments;
  int colorTrack = -1, depthTrack = -1, irTrack = -1, imuTrack = -1;  // indexes into tracks
  std::vector<std::pair<std::string, int>> customTracks;  // K4A_CUSTOM_TRACK_<name> -> index
  bool segmentSizeKnown = true;  // false for a recording whose writer did not finish

  const TagInfo* findTag(std::string_view name) const noexcept;
  int customTrackIndex(std::string_view name) const noexcept;  // -1 if absent
};

enum class BlockStatus : std::uint8_t {
  Ok,
  End,        // no more blocks
  Corrupt,    // a damaged element was skipped (see lastError()); call again
  Truncated,  // the file ends inside a cluster: the blocks before were returned; next is End
  IoError,
};

// One block: its frames are `frameCount` runs of `frameSize` bytes from `payloadOffset`.
struct BlockRef {
  int track = -1;  // index into RecordingInfo::tracks; -1 for an unknown track number
  std::int64_t deviceTimestampUs = 0;  // cluster time + block time + start offset
  std::uint64_t payloadOffset = 0;
  std::uint32_t payloadSize = 0;
  std::uint32_t frameCount = 0;
  std::uint32_t frameSize = 0;
  std::uint64_t elementOffset = 0;  // where the SimpleBlock/BlockGroup starts, for messages
};

class MkvReader {
 public:
  static core::Expected<std::unique_ptr<MkvReader>> open(const std::string& path);
  ~MkvReader();
  MkvReader(const MkvReader&) = delete;
  MkvReader& operator=(const MkvReader&) = delete;

  const RecordingInfo& info() const noexcept { return m_info; }

  // The next block in file order. No heap allocation (except for the error message of a
  // defect).
  BlockStatus nextBlock(BlockRef& out) noexcept;
  // Reads frame `index` of a block into dst (capacity bytes). False on I/O error or overflow.
  bool readFrame(const BlockRef& b, std::uint32_t index, std::uint8_t* dst,
                 std::size_t capacity) noexcept;
  // Back to the first cluster.
  void rewind() noexcept;

  std::uint64_t fileSize() const noexcept { return m_fileSize; }
  const std::string& lastError() const noexcept { return m_error; }

  struct Element {
    std::uint32_t id = 0;
    std::uint64_t offset = 0;      // of the ID
    std::uint64_t dataOffset = 0;  // of the payload
    std::uint64_t size = 0;        // payload bytes (to the parent's end when unknownSize)
    bool unknownSize = false;
    std::uint64_t end() const noexcept { return dataOffset + size; }
  };

 private:
  MkvReader() = default;
  enum class HeaderStatus : std::uint8_t { Ok, Eof, Bad };
  HeaderStatus readElement(std::uint64_t pos, std::uint64_t parentEnd, Element& e) noexcept;
  bool readBytes(std::uint64_t pos, void* dst, std::size_t n) noexcept;
  core::Status parseHeader();
  core::Status parseLevel1(const Element& e);
  core::Status interpret();
  BlockStatus corrupt(std::uint64_t offset, const char* what) noexcept;
  void truncatedAt(std::uint64_t offset, const char* what) noexcept;  // sets lastError()
  BlockStatus parseBlock(const Element& block, std::uint64_t elementOffset, BlockRef& out) noexcept;

  friend struct ReaderParsing;

  int m_fd = -1;
  std::uint64_t m_fileSize = 0;
  std::unique_ptr<std::uint8_t[]> m_cache;
  std::uint64_t m_cacheStart = 0;
  std::size_t m_cacheLen = 0;
  RecordingInfo m_info;
  std::uint64_t m_timecodeScaleNs = 1'000'000;  // Matroska's default until Info says otherwise
  std::uint64_t m_segmentData = 0;
  std::uint64_t m_segmentEnd = 0;
  std::uint64_t m_firstCluster = 0;
  // Iteration state.
  std::uint64_t m_pos = 0;
  bool m_inCluster = false;
  bool m_clusterUnknownSize = false;
  bool m_clusterTruncated = false;
  bool m_haveClusterTime = false;
  std::uint64_t m_clusterEnd = 0;
  std::uint64_t m_clusterStart = 0;
  std::uint64_t m_clusterTime = 0;
  bool m_ended = false;
  std::string m_error;
};

}  // namespace nasion::hal::mkv
