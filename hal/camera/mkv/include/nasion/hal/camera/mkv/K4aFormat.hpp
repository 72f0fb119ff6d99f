// Facts of the Azure Kinect recording format (k4arecorder .mkv), from the SDK's record/playback
// source (microsoft/Azure-Kinect-Sensor-SDK: src/record/sdk/record.cpp, src/record/internal/
// matroska_write.cpp, matroska_read.cpp, include/k4ainternal/matroska_common.h). Shared by the
// writer and the reader so that both agree by construction.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "nasion/hal/camera/Camera.hpp"

namespace nasion::hal::mkv {

inline constexpr std::uint64_t kTimecodeScaleNs = 1000;      // block times are in microseconds
inline constexpr std::int64_t kMaxClusterLengthUs = 32'000;  // MAX_CLUSTER_LENGTH_NS
inline constexpr std::int64_t kCueGapUs = 1'000'000;         // CUE_ENTRY_GAP_NS

inline constexpr std::string_view kCodecVfw = "V_MS/VFW/FOURCC";
inline constexpr std::string_view kCodecImu = "S_K4A/IMU";
inline constexpr std::uint8_t kTrackVideo = 1;
inline constexpr std::uint8_t kTrackSubtitle = 0x11;

inline constexpr std::string_view kTrackColor = "COLOR";
inline constexpr std::string_view kTrackDepth = "DEPTH";
inline constexpr std::string_view kTrackIr = "IR";
inline constexpr std::string_view kTrackIrLegacy = "DEPTH_IR";
inline constexpr std::string_view kTrackImu = "IMU";

inline constexpr std::string_view kCalibrationFileName = "calibration.json";
inline constexpr std::string_view kAttachmentMime = "application/octet-stream";
inline constexpr std::string_view kCustomTrackTagPrefix = "K4A_CUSTOM_TRACK_";

namespace tag {
inline constexpr std::string_view kColorTrack = "K4A_COLOR_TRACK";
inline constexpr std::string_view kColorMode = "K4A_COLOR_MODE";
inline constexpr std::string_view kDepthTrack = "K4A_DEPTH_TRACK";
inline constexpr std::string_view kDepthMode = "K4A_DEPTH_MODE";
inline constexpr std::string_view kIrTrack = "K4A_IR_TRACK";
inline constexpr std::string_view kIrMode = "K4A_IR_MODE";
inline constexpr std::string_view kImuTrack = "K4A_IMU_TRACK";
inline constexpr std::string_view kImuMode = "K4A_IMU_MODE";
inline constexpr std::string_view kDepthDelayNs = "K4A_DEPTH_DELAY_NS";
inline constexpr std::string_view kWiredSyncMode = "K4A_WIRED_SYNC_MODE";
inline constexpr std::string_view kSubordinateDelayNs = "K4A_SUBORDINATE_DELAY_NS";
inline constexpr std::string_view kColorFirmware = "K4A_COLOR_FIRMWARE_VERSION";
inline constexpr std::string_view kDepthFirmware = "K4A_DEPTH_FIRMWARE_VERSION";
inline constexpr std::string_view kSerial = "K4A_DEVICE_SERIAL_NUMBER";
inline constexpr std::string_view kStartOffsetNs = "K4A_START_OFFSET_NS";
inline constexpr std::string_view kCalibrationFile = "K4A_CALIBRATION_FILE";
}  // namespace tag

// FOURCC codes as little-endian uint32 (biCompression).
constexpr std::uint32_t fourcc(char a, char b, char c, char d) {
  return static_cast<std::uint32_t>(static_cast<unsigned char>(a)) |
         static_cast<std::uint32_t>(static_cast<unsigned char>(b)) << 8 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(c)) << 16 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(d)) << 24;
}
inline constexpr std::uint32_t kFourccMjpg = fourcc('M', 'J', 'P', 'G');
inline constexpr std::uint32_t kFourccNv12 = fourcc('N', 'V', '1', '2');
inline constexpr std::uint32_t kFourccYuy2 = fourcc('Y', 'U', 'Y', '2');
inline constexpr std::uint32_t kFourccBgra = fourcc('B', 'G', 'R', 'A');
inline constexpr std::uint32_t kFourccB16g = fourcc('b', '1', '6', 'g');

// The 40-byte BITMAPINFOHEADER stored as CodecPrivate, little-endian.
inline constexpr std::size_t kBitmapInfoHeaderSize = 40;
struct BitmapInfoHeader {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::uint16_t bitCount = 0;
  std::uint32_t compression = 0;  // FOURCC
  std::uint32_t sizeImage = 0;
};
std::array<std::uint8_t, kBitmapInfoHeaderSize> encode(const BitmapInfoHeader& h) noexcept;
// nullopt unless exactly 40 bytes with biSize 40.
std::optional<BitmapInfoHeader> decodeBitmapInfoHeader(const std::uint8_t* data,
                                                       std::size_t size) noexcept;
BitmapInfoHeader colorBitmapInfo(const DeviceConfig& c) noexcept;
BitmapInfoHeader depthBitmapInfo(const DeviceConfig& c) noexcept;  // also IR

std::optional<ColorFormat> colorFormatFromFourcc(std::uint32_t f) noexcept;
std::uint32_t fourccOf(ColorFormat f) noexcept;

// Tag values.
std::string_view colorModeString(const DeviceConfig& c);  // "MJPG_1080P", ...
std::optional<DepthMode> depthModeFromString(std::string_view s) noexcept;
std::optional<WiredSyncMode> syncModeFromString(std::string_view s) noexcept;
std::optional<ColorResolution> colorResolutionFromSize(int width, int height) noexcept;

// The IMU sample (matroska_common.h, #pragma pack(1)): timestamps in ns of device time.
inline constexpr std::size_t kImuSampleSize = 40;
struct ImuSample {
  std::uint64_t accTimestampNs = 0;
  float acc[3] = {};
  std::uint64_t gyroTimestampNs = 0;
  float gyro[3] = {};
};
std::array<std::uint8_t, kImuSampleSize> encode(const ImuSample& s) noexcept;
ImuSample decodeImuSample(const std::uint8_t* data) noexcept;

// EBML / Matroska element IDs used by the reader (with their marker bits, as written).
namespace id {
inline constexpr std::uint32_t kEbml = 0x1A45DFA3, kDocType = 0x4282, kDocTypeReadVersion = 0x4285,
                               kVoid = 0xEC, kCrc32 = 0xBF;
inline constexpr std::uint32_t kSegment = 0x18538067, kSeekHead = 0x114D9B74, kInfo = 0x1549A966,
                               kTracks = 0x1654AE6B, kCluster = 0x1F43B675, kCues = 0x1C53BB6B,
                               kAttachments = 0x1941A469, kTags = 0x1254C367,
                               kChapters = 0x1043A770;
inline constexpr std::uint32_t kTimecodeScale = 0x2AD7B1, kDuration = 0x4489;
inline constexpr std::uint32_t kTrackEntry = 0xAE, kTrackNumber = 0xD7, kTrackUid = 0x73C5,
                               kTrackType = 0x83, kTrackName = 0x536E, kCodecId = 0x86,
                               kCodecPrivate = 0x63A2, kDefaultDuration = 0x23E383, kVideo = 0xE0,
                               kPixelWidth = 0xB0, kPixelHeight = 0xBA;
inline constexpr std::uint32_t kClusterTimecode = 0xE7, kSimpleBlock = 0xA3, kBlockGroup = 0xA0,
                               kBlock = 0xA1, kBlockDuration = 0x9B;
inline constexpr std::uint32_t kAttachedFile = 0x61A7, kFileName = 0x466E, kFileMime = 0x4660,
                               kFileData = 0x465C, kFileUid = 0x46AE;
inline constexpr std::uint32_t kTag = 0x7373, kTargets = 0x63C0, kTargetType = 0x63CA,
                               kTagTrackUid = 0x63C5, kTagAttachmentUid = 0x63C6,
                               kSimpleTag = 0x67C8, kTagName = 0x45A3, kTagString = 0x4487;
}  // namespace id

}  // namespace nasion::hal::mkv
