// Write -> read round trips of Azure Kinect recordings (libmatroska writer, our reader, the
// playback source), the SDK reader's checks as assertions, FFmpeg reading our files, and damaged
// files of every kind.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <random>

#include "RecordingFixture.hpp"
#include "nasion/hal/camera/mkv/K4aFormat.hpp"
#include "nasion/hal/camera/mkv/MkvReader.hpp"
#include "nasion/hal/camera/recorded/RecordedSource.hpp"

namespace nasion::hal {
namespace {

using test::captureTimeUs;
using test::framesFor;
using test::tempPath;
using test::WriteOptions;
using test::writeRecording;

DeviceConfig config720(ColorFormat f = ColorFormat::Mjpg) {
  DeviceConfig c;
  c.colorFormat = f;
  c.colorResolution = ColorResolution::R720p;
  c.depthMode = DepthMode::NfovUnbinned;
  c.fps = 30;
  c.syncMode = WiredSyncMode::Subordinate;
  c.depthDelayOffColorUs = -80;
  c.subordinateDelayOffMasterUs = 160;
  c.imuEnabled = true;
  return c;
}

std::vector<std::uint8_t> readAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void writeAll(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

// Plays a recording and checks every capture against what writeRecording wrote.
void expectPlaysBack(const std::string& path, const DeviceConfig& c, const WriteOptions& o,
                     int expectedCaptures) {
  auto src = RecordedSource::open(path);
  ASSERT_TRUE(src.ok()) << src.error().message;
  const DeviceConfig& r = (*src)->info().config;
  EXPECT_EQ(r.colorEnabled, c.colorEnabled);
  EXPECT_EQ(r.colorFormat, c.colorFormat);
  EXPECT_EQ(r.colorResolution, c.colorResolution);
  EXPECT_EQ(r.depthEnabled, c.depthEnabled);
  EXPECT_EQ(r.irEnabled, c.irEnabled);
  EXPECT_EQ(r.depthMode, c.depthMode);
  EXPECT_EQ(r.fps, c.fps);
  EXPECT_EQ(r.syncMode, c.syncMode);
  EXPECT_EQ(r.depthDelayOffColorUs, c.colorEnabled && c.depthEnabled ? c.depthDelayOffColorUs : 0);
  if (c.syncMode == WiredSyncMode::Subordinate) {
    EXPECT_EQ(r.subordinateDelayOffMasterUs, c.subordinateDelayOffMasterUs);
  }
  EXPECT_EQ(r.imuEnabled, c.imuEnabled);
  EXPECT_EQ((*src)->info().device.serial, "000123412312");
  EXPECT_EQ((*src)->info().device.colorFirmware, "1.6.110");
  EXPECT_EQ((*src)->info().device.depthFirmware, "1.6.79");
  EXPECT_EQ((*src)->info().calibrationJson, test::calibrationJson());

  int k = 0, got = 0;
  PooledCapture pc;
  std::vector<DataEvent> events(64);
  int imuEvents = 0, customEvents = 0;
  while ((*src)->next(pc) == ReadStatus::Ok) {
    while (std::find(o.skip.begin(), o.skip.end(), k) != o.skip.end()) ++k;
    const test::Frames f = framesFor(c, k);
    const Capture& cap = pc.capture;
    EXPECT_EQ(cap.sequence, static_cast<std::uint64_t>(got));
    const std::int64_t t = captureTimeUs(c, k);
    if (c.colorEnabled) {
      ASSERT_TRUE(cap.color.present()) << "capture " << k;
      EXPECT_EQ(cap.color.deviceTimestampUs, t);
      EXPECT_EQ(cap.deviceTimestampUs, t);
      ASSERT_EQ(cap.color.size, f.color.size());
      EXPECT_EQ(0, std::memcmp(cap.color.data, f.color.data(), f.color.size())) << "capture " << k;
    }
    if (c.depthEnabled) {
      ASSERT_TRUE(cap.depth.present());
      EXPECT_EQ(cap.depth.deviceTimestampUs, t + c.depthDelayOffColorUs);
      EXPECT_EQ(cap.depth.width, core::imageSize(c.depthMode).width);
      ASSERT_EQ(cap.depth.size, f.depth.size() * 2);
      EXPECT_EQ(0, std::memcmp(cap.depth.u16(), f.depth.data(), cap.depth.size)) << "capture " << k;
    }
    if (c.irEnabled) {
      ASSERT_TRUE(cap.ir.present());
      EXPECT_EQ(0, std::memcmp(cap.ir.u16(), f.ir.data(), cap.ir.size));
    }
    const std::size_t n = (*src)->drainEvents(events);
    for (std::size_t i = 0; i < n; ++i) {
      if (events[i].track == kImuTrack) {
        ASSERT_EQ(events[i].size, mkv::kImuSampleSize);
        const mkv::ImuSample s = mkv::decodeImuSample(events[i].payload);
        EXPECT_EQ(events[i].deviceTimestampUs, static_cast<std::int64_t>(s.accTimestampNs / 1000));
        EXPECT_EQ(s.gyroTimestampNs, s.accTimestampNs + 500);
        ++imuEvents;
      } else {
        EXPECT_EQ(events[i].track, 0);
        ASSERT_EQ(events[i].size, 3);
        EXPECT_EQ(events[i].payload[2], 0xAB);
        ++customEvents;
      }
    }
    ++k;
    ++got;
  }
  EXPECT_EQ(got, expectedCaptures);
  EXPECT_EQ((*src)->counters().corruptBlocks, 0u);
  EXPECT_EQ((*src)->counters().incompleteCaptures, 0u);
  if (c.imuEnabled) {
    EXPECT_GE(imuEvents, (expectedCaptures - 1) * o.imuPerCapture);
  }
  if (o.customTrack) {
    EXPECT_GE(customEvents, (expectedCaptures - 1) / 2);
  }
}

TEST(Recording, RoundTripEveryColorFormat) {
  for (ColorFormat f :
       {ColorFormat::Mjpg, ColorFormat::Nv12, ColorFormat::Yuy2, ColorFormat::Bgra}) {
    SCOPED_TRACE(toString(f));
    const DeviceConfig c = config720(f);
    const std::string path = tempPath(std::string("fmt-") + toString(f) + ".mkv");
    writeRecording(path, c);
    expectPlaysBack(path, c, {}, 5);
  }
}

TEST(Recording, RoundTripEveryDepthMode) {
  for (DepthMode m : core::kAllDepthModes) {
    SCOPED_TRACE(core::toString(m));
    DeviceConfig c = config720();
    c.depthMode = m;
    c.depthEnabled = m != DepthMode::PassiveIr;
    c.fps = m == DepthMode::WfovUnbinned || m == DepthMode::PassiveIr ? 15 : 30;
    const std::string path = tempPath(std::string("depth-") + core::toString(m) + ".mkv");
    writeRecording(path, c, {.captures = 3});
    expectPlaysBack(path, c, {.captures = 3}, 3);
  }
}

TEST(Recording, RoundTripEveryColorResolution) {
  for (ColorResolution r : core::kAllColorResolutions) {
    SCOPED_TRACE(core::toString(r));
    DeviceConfig c = config720();
    c.colorResolution = r;
    c.fps = r == ColorResolution::R3072p ? 15 : 30;
    c.imuEnabled = false;
    const std::string path = tempPath(std::string("res-") + core::toString(r) + ".mkv");
    writeRecording(path, c, {.captures = 2, .customTrack = false});
    expectPlaysBack(path, c, {.captures = 2, .customTrack = false}, 2);
  }
}

TEST(Recording, WrittenFilesPassEveryReaderCheck) {
  const DeviceConfig c = config720();
  const std::string path = tempPath("checks.mkv");
  writeRecording(path, c);
  auto r = mkv::MkvReader::open(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const mkv::RecordingInfo& in = (*r)->info();
  EXPECT_TRUE(in.segmentSizeKnown);
  ASSERT_GE(in.colorTrack, 0);
  ASSERT_GE(in.depthTrack, 0);
  ASSERT_GE(in.irTrack, 0);
  ASSERT_GE(in.imuTrack, 0);
  EXPECT_EQ(in.tracks[static_cast<std::size_t>(in.colorTrack)].number, 1u);
  for (int idx : {in.colorTrack, in.depthTrack, in.irTrack}) {
    const mkv::TrackInfo& t = in.tracks[static_cast<std::size_t>(idx)];
    EXPECT_EQ(t.codecId, mkv::kCodecVfw);
    EXPECT_EQ(t.type, mkv::kTrackVideo);
    ASSERT_EQ(t.codecPrivate.size(), 40u);  // BITMAPINFOHEADER
    const auto h = mkv::decodeBitmapInfoHeader(t.codecPrivate.data(), t.codecPrivate.size());
    ASSERT_TRUE(h.has_value());
    EXPECT_EQ(static_cast<int>(h->width), t.pixelWidth);
    EXPECT_EQ(static_cast<int>(h->height), t.pixelHeight);
    EXPECT_EQ(t.defaultDurationNs, 33'333'333u);  // 30 fps, equal on every video track
    if (idx == in.colorTrack) {
      EXPECT_EQ(h->compression, mkv::kFourccMjpg);
      EXPECT_EQ(h->bitCount, 24);
    } else {
      EXPECT_EQ(h->compression, mkv::kFourccB16g);
      EXPECT_EQ(t.pixelWidth, 640);  // NFOV unbinned
      EXPECT_EQ(t.pixelHeight, 576);
      EXPECT_EQ(h->sizeImage, 640u * 576u * 2u);
    }
  }
  const mkv::TrackInfo& imu = in.tracks[static_cast<std::size_t>(in.imuTrack)];
  EXPECT_EQ(imu.codecId, mkv::kCodecImu);
  EXPECT_EQ(imu.type, mkv::kTrackSubtitle);
  auto tagValue = [&](std::string_view n) {
    const mkv::TagInfo* t = in.findTag(n);
    return t != nullptr ? t->value : std::string("<missing>");
  };
  EXPECT_EQ(tagValue(mkv::tag::kColorMode), "MJPG_720P");
  EXPECT_EQ(tagValue(mkv::tag::kDepthMode), "NFOV_UNBINNED");
  EXPECT_EQ(tagValue(mkv::tag::kIrMode), "ACTIVE");
  EXPECT_EQ(tagValue(mkv::tag::kImuMode), "ON");
  EXPECT_EQ(tagValue(mkv::tag::kWiredSyncMode), "SUBORDINATE");
  EXPECT_EQ(tagValue(mkv::tag::kDepthDelayNs), "-80000");
  EXPECT_EQ(tagValue(mkv::tag::kSubordinateDelayNs), "160000");
  EXPECT_EQ(tagValue(mkv::tag::kCalibrationFile), "calibration.json");
  EXPECT_EQ(tagValue(mkv::tag::kColorTrack),
            std::to_string(in.tracks[static_cast<std::size_t>(in.colorTrack)].uid));
  EXPECT_EQ(in.findTag(mkv::tag::kColorTrack)->targetType, "TRACK");
  EXPECT_EQ(in.findTag(mkv::tag::kCalibrationFile)->targetType, "ATTACHMENT");
  // Device time = block time + start offset; the first cluster starts at the first sample.
  EXPECT_EQ(in.startOffsetUs, test::kStartUs - 80);  // the depth image is the earliest sample
  EXPECT_NEAR(in.durationUs, static_cast<double>(captureTimeUs(c, 4) + 6000 - in.startOffsetUs),
              1.0);
  ASSERT_EQ(in.customTracks.size(), 1u);
  EXPECT_EQ(in.customTracks[0].first, "TMS_TRIGGER");
  ASSERT_EQ(in.attachments.size(), 1u);
  EXPECT_EQ(in.attachments[0].mimeType, mkv::kAttachmentMime);
}

TEST(Recording, FfprobeReadsOurFiles) {
  const DeviceConfig c = config720();
  const std::string path = tempPath("ffprobe.mkv");
  writeRecording(path, c, {.captures = 10});
  const std::string cmd = "ffprobe -v error -show_streams -show_format -of json " + path + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p) != nullptr) out += buf.data();
  ASSERT_EQ(pclose(p), 0) << out;
  const auto doc = nlohmann::json::parse(out, nullptr, false);
  ASSERT_FALSE(doc.is_discarded()) << out;
  EXPECT_EQ(doc["format"]["format_name"], "matroska,webm");
  const auto& streams = doc["streams"];
  ASSERT_EQ(streams.size(), 6u) << out;  // COLOR, DEPTH, IR, IMU, TMS_TRIGGER, calibration.json
  EXPECT_EQ(streams[0]["codec_type"], "video");
  EXPECT_EQ(streams[0]["codec_name"], "mjpeg");
  EXPECT_EQ(streams[0]["width"], 1280);
  EXPECT_EQ(streams[0]["height"], 720);
  EXPECT_EQ(streams[0]["tags"]["title"], "COLOR");
  EXPECT_EQ(streams[0]["r_frame_rate"], "30/1");
  EXPECT_EQ(streams[1]["codec_type"], "video");
  EXPECT_EQ(streams[1]["codec_tag_string"], "b16g");
  EXPECT_EQ(streams[1]["width"], 640);
  EXPECT_EQ(streams[1]["height"], 576);
  EXPECT_EQ(streams[1]["tags"]["title"], "DEPTH");
  EXPECT_EQ(streams[2]["tags"]["title"], "IR");
  EXPECT_EQ(streams[3]["codec_type"], "subtitle");
  EXPECT_EQ(streams[5]["codec_type"], "attachment");
  EXPECT_EQ(streams[5]["tags"]["filename"], "calibration.json");
}

TEST(Recording, TimestampGapsAreCountedAndReported) {
  const DeviceConfig c = config720();
  const std::string path = tempPath("gap.mkv");
  const WriteOptions o{.captures = 6, .customTrack = false, .skip = {3}};
  writeRecording(path, c, o);
  auto src = RecordedSource::open(path);
  ASSERT_TRUE(src.ok());
  PooledCapture pc;
  std::vector<std::uint32_t> dropped;
  while ((*src)->next(pc) == ReadStatus::Ok) dropped.push_back(pc.capture.droppedBefore);
  ASSERT_EQ(dropped.size(), 5u);
  EXPECT_EQ(dropped, (std::vector<std::uint32_t>{0, 0, 0, 1, 0}));
  EXPECT_EQ((*src)->counters().timestampGaps, 1u);
}

TEST(Recording, PoolExhaustionDropsAndCounts) {
  const DeviceConfig c = config720();
  const std::string path = tempPath("pool.mkv");
  writeRecording(path, c, {.captures = 5});
  auto src = RecordedSource::open(path, {.poolDepth = 2});
  ASSERT_TRUE(src.ok());
  PooledCapture a, b, d;
  ASSERT_EQ((*src)->next(a), ReadStatus::Ok);
  ASSERT_EQ((*src)->next(b), ReadStatus::Ok);
  EXPECT_EQ((*src)->next(d), ReadStatus::PoolExhausted);  // both buffers held downstream
  EXPECT_EQ((*src)->counters().dropped, 1u);
  a.frame.reset();
  ASSERT_EQ((*src)->next(d), ReadStatus::Ok);
  EXPECT_EQ(d.capture.droppedBefore, 1u);
  EXPECT_EQ(d.capture.deviceTimestampUs, captureTimeUs(c, 3));
}

TEST(Recording, WriterRejectsBadInput) {
  DeviceConfig c = config720();
  c.fps = 25;
  EXPECT_FALSE(mkv::MkvWriter::create(tempPath("bad.mkv"), test::specFor(c, {})).ok());
  c = config720();
  auto w = mkv::MkvWriter::create(tempPath("bad2.mkv"), test::specFor(c, {}));
  ASSERT_TRUE(w.ok());
  Capture cap;  // no images
  EXPECT_FALSE((*w)->writeCapture(cap).ok());
  mkv::RecordingSpec spec = test::specFor(c, {});
  spec.customTracks.push_back({"lower case", "S_X", {}});
  EXPECT_FALSE(mkv::MkvWriter::create(tempPath("bad3.mkv"), spec).ok());
}

// ---- damaged files --------------------------------------------------------------------------

TEST(Damaged, TruncatedHeaderNamesTheOffset) {
  const std::string path = tempPath("trunc-src.mkv");
  writeRecording(path, config720());
  const auto bytes = readAll(path);
  for (std::size_t cut :
       {std::size_t{0}, std::size_t{3}, std::size_t{40}, std::size_t{200}, std::size_t{900}}) {
    const std::string p = tempPath("trunc.mkv");
    writeAll(p, std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + static_cast<long>(cut)));
    auto r = mkv::MkvReader::open(p);
    ASSERT_FALSE(r.ok()) << "cut at " << cut;
    EXPECT_NE(r.error().message.find(p + ": "), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("offset"), std::string::npos) << r.error().message;
  }
}

TEST(Damaged, FileCutMidClusterPlaysUpToTheCut) {
  const DeviceConfig c = config720();
  const std::string path = tempPath("cut-src.mkv");
  writeRecording(path, c, {.captures = 8});
  const auto bytes = readAll(path);
  const std::string p = tempPath("cut.mkv");
  writeAll(p, std::vector<std::uint8_t>(bytes.begin(),
                                        bytes.begin() + static_cast<long>(bytes.size() * 6 / 10)));
  auto src = RecordedSource::open(p);
  ASSERT_TRUE(src.ok()) << src.error().message;
  PooledCapture pc;
  int n = 0;
  ReadStatus st;
  while ((st = (*src)->next(pc)) == ReadStatus::Ok) {
    if (pc.capture.color.present()) {
      const auto f = framesFor(c, static_cast<int>(pc.capture.sequence));
      EXPECT_EQ(0, std::memcmp(pc.capture.color.data, f.color.data(), f.color.size()));
    }
    ++n;
  }
  EXPECT_EQ(st, ReadStatus::EndOfStream);
  EXPECT_GE(n, 3);
  EXPECT_LT(n, 8);
  EXPECT_NE((*src)->lastError().find("ends inside a cluster"), std::string::npos)
      << (*src)->lastError();
}

std::size_t find(const std::vector<std::uint8_t>& hay, std::string_view needle) {
  const auto it = std::search(hay.begin(), hay.end(), needle.begin(), needle.end());
  return static_cast<std::size_t>(it - hay.begin());
}

std::size_t find(const std::vector<std::uint8_t>& hay, const std::vector<std::uint8_t>& needle) {
  const auto it = std::search(hay.begin(), hay.end(), needle.begin(), needle.end());
  return static_cast<std::size_t>(it - hay.begin());
}

// The fixture with its TimecodeScale (1000, in 2 bytes) rewritten as an 8-byte value: 6 bytes
// more, taken from the WritingApp string beside it in Info, so that no offset moves.
std::vector<std::uint8_t> withTimecodeScale(std::uint64_t scale) {
  auto b = readAll(std::string(NASION_TEST_DATA_DIR) + "/mkv/color-imu-trigger.mkv");
  const std::size_t at = find(b, std::vector<std::uint8_t>{0x2A, 0xD7, 0xB1, 0x82, 0x03, 0xE8});
  const std::size_t app = find(b, std::vector<std::uint8_t>{0x57, 0x41, 0xA1});  // WritingApp, 33 B
  EXPECT_LT(at, app);
  EXPECT_LT(app, b.size());
  std::vector<std::uint8_t> out(b.begin(), b.begin() + static_cast<long>(at));
  for (std::uint8_t v : std::initializer_list<std::uint8_t>{0x2A, 0xD7, 0xB1, 0x88})
    out.push_back(v);
  for (int i = 7; i >= 0; --i) out.push_back(static_cast<std::uint8_t>(scale >> (8 * i)));
  out.insert(out.end(), b.begin() + static_cast<long>(at) + 6, b.begin() + static_cast<long>(app));
  for (std::uint8_t v : std::initializer_list<std::uint8_t>{0x57, 0x41, 0x9B})  // 27 bytes of it
    out.push_back(v);
  out.insert(out.end(), b.begin() + static_cast<long>(app) + 3,
             b.begin() + static_cast<long>(app) + 3 + 27);
  out.insert(out.end(), b.begin() + static_cast<long>(app) + 3 + 33, b.end());
  EXPECT_EQ(out.size(), b.size());
  return out;
}

// TimecodeScale was unbounded and multiplied as int64: 2^62 ns per tick overflowed on the first
// block (undefined behaviour; garbage device times).
TEST(Damaged, TimecodeScaleIsBounded) {
  const std::string p = tempPath("scale.mkv");
  writeAll(p, withTimecodeScale(1000));  // the splice itself changes nothing
  ASSERT_TRUE(mkv::MkvReader::open(p).ok());
  writeAll(p, withTimecodeScale(std::uint64_t{1} << 62));
  auto r = mkv::MkvReader::open(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("offset 1084: TimecodeScale 4611686018427387904 ns is outside "
                                   "1..1000000000"),
            std::string::npos)
      << r.error().message;
  writeAll(p, withTimecodeScale(1'000'000'000));  // the largest allowed: times still in range
  auto big = RecordedSource::open(p);
  ASSERT_TRUE(big.ok()) << big.error().message;
  PooledCapture pc;
  ASSERT_EQ((*big)->next(pc), ReadStatus::Ok);
  EXPECT_GT(pc.capture.deviceTimestampUs, 0);
}

// Element counts were unbounded (a 3 MB file of tiny elements made `nasion inspect` use 700 MB).
TEST(Damaged, ElementCountsAreBounded) {
  const std::string p = tempPath("many-tracks.mkv");
  mkv::RecordingSpec spec = test::specFor(config720(), {});
  for (int i = 0; i < 70; ++i) spec.customTracks.push_back({"T" + std::to_string(i), "S_X", {}});
  auto w = mkv::MkvWriter::create(p, spec);
  ASSERT_TRUE(w.ok()) << w.error().message;
  ASSERT_TRUE((*w)->close().ok());
  auto r = mkv::MkvReader::open(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("more than 64 tracks"), std::string::npos) << r.error().message;
}

// Attachments were exempt from the 64 MiB cap of metadata elements: the fixture with 65 MiB of
// Void inside its Attachments (a sparse file) is refused before anything is read of it.
TEST(Damaged, AttachmentsAreUnderTheSizeCap) {
  const auto b = readAll(std::string(NASION_TEST_DATA_DIR) + "/mkv/color-imu-trigger.mkv");
  // The element (not the SeekHead's SeekID of it), with its 2-byte size 0x52D7 = 4823.
  const std::size_t at = find(b, std::vector<std::uint8_t>{0x19, 0x41, 0xA4, 0x69, 0x52, 0xD7});
  ASSERT_LT(at, b.size());
  const std::uint64_t oldSize = 4823, pad = 65ull << 20, voidHeader = 1 + 8;
  const std::uint64_t newSize = oldSize + voidHeader + pad;
  std::vector<std::uint8_t> head(b.begin(), b.begin() + static_cast<long>(at) + 4);
  head.push_back(0x01);  // an 8-byte size
  for (int i = 6; i >= 0; --i) head.push_back(static_cast<std::uint8_t>(newSize >> (8 * i)));
  head.insert(head.end(), b.begin() + static_cast<long>(at) + 6,
              b.begin() + static_cast<long>(at) + 6 + static_cast<long>(oldSize));
  head.push_back(0xEC);  // Void, 8-byte size, then the hole
  head.push_back(0x01);
  for (int i = 6; i >= 0; --i) head.push_back(static_cast<std::uint8_t>(pad >> (8 * i)));
  // The Segment's size (8 bytes at offset 44) grows by as much.
  std::uint64_t seg = 0;
  for (int i = 1; i < 8; ++i) seg = (seg << 8) | head[44 + static_cast<std::size_t>(i)];
  seg += newSize - oldSize + 6;
  for (int i = 1; i < 8; ++i)
    head[44 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(seg >> (8 * (7 - i)));
  const std::string p = tempPath("big-attachments.mkv");
  {
    std::ofstream f(p, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(head.data()), static_cast<std::streamsize>(head.size()));
    f.seekp(static_cast<std::streamoff>(head.size() + pad));
    f.write(reinterpret_cast<const char*>(b.data()) + at + 6 + oldSize,
            static_cast<std::streamsize>(b.size() - at - 6 - oldSize));
  }
  auto r = mkv::MkvReader::open(p);
  std::remove(p.c_str());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("offset " + std::to_string(at) + ": element 0x1941A469 of " +
                                   std::to_string(newSize) + " bytes"),
            std::string::npos)
      << r.error().message;
}

// A file that ends early says so, and where.
TEST(Damaged, ACutFileIsReportedAsTruncatedAtItsEnd) {
  const auto b = readAll(std::string(NASION_TEST_DATA_DIR) + "/mkv/color-imu-trigger.mkv");
  const std::string p = tempPath("cut-anywhere.mkv");
  for (std::size_t cut : {std::size_t{30}, std::size_t{60}, std::size_t{1200}, std::size_t{3000},
                          std::size_t{6500}, std::size_t{7100}}) {
    writeAll(p, std::vector<std::uint8_t>(b.begin(), b.begin() + static_cast<long>(cut)));
    const std::string want = p + ": truncated at offset " + std::to_string(cut) + ": ";
    auto src = RecordedSource::open(p, {.requireCalibration = false});
    if (!src.ok()) {
      EXPECT_NE(src.error().message.find(want), std::string::npos) << src.error().message;
      continue;
    }
    PooledCapture pc;
    while ((*src)->next(pc) == ReadStatus::Ok) {
    }
    EXPECT_TRUE((*src)->truncated()) << "cut at " << cut;
    EXPECT_NE((*src)->lastError().find(want), std::string::npos) << (*src)->lastError();
  }
}

TEST(Damaged, WrongFourccIsRejectedByName) {
  const std::string path = tempPath("fourcc-src.mkv");
  writeRecording(path, config720());
  auto bytes = readAll(path);
  const std::size_t at = find(bytes, "MJPG");  // biCompression of the COLOR track's header
  ASSERT_LT(at, bytes.size());
  std::memcpy(&bytes[at], "XVID", 4);
  const std::string p = tempPath("fourcc.mkv");
  writeAll(p, bytes);
  auto r = mkv::MkvReader::open(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("COLOR track: unsupported FOURCC"), std::string::npos)
      << r.error().message;
}

TEST(Damaged, MissingCalibrationAttachment) {
  const std::string path = tempPath("nocal.mkv");
  writeRecording(path, config720(), {.calibration = false});
  auto src = RecordedSource::open(path);
  ASSERT_FALSE(src.ok());
  EXPECT_NE(src.error().message.find("no calibration attachment"), std::string::npos)
      << src.error().message;
  auto lenient = RecordedSource::open(path, {.requireCalibration = false});
  EXPECT_TRUE(lenient.ok());
}

TEST(Damaged, RandomCorruptionNeverCrashes) {
  const DeviceConfig c = config720();
  const std::string path = tempPath("rand-src.mkv");
  writeRecording(path, c, {.captures = 6});
  const auto bytes = readAll(path);
  std::mt19937 rng(7);
  int opened = 0, played = 0;
  for (int trial = 0; trial < 150; ++trial) {
    auto b = bytes;
    const int flips = 1 + trial % 20;
    for (int i = 0; i < flips; ++i)
      b[rng() % b.size()] ^= static_cast<std::uint8_t>(1 + rng() % 255);
    const std::string p = tempPath("rand.mkv");
    writeAll(p, b);
    auto src = RecordedSource::open(p, {.requireCalibration = false});
    if (!src.ok()) {
      EXPECT_NE(src.error().message.find(p), std::string::npos);
      continue;
    }
    ++opened;
    PooledCapture pc;
    int n = 0;
    while ((*src)->next(pc) == ReadStatus::Ok && n < 100) ++n;
    played += n;
  }
  EXPECT_GT(opened, 0);  // most flips land in frame data, which playback carries through
  EXPECT_GT(played, 0);
}

TEST(Damaged, KilledWriterLeavesCompleteClustersReadable) {
  const DeviceConfig c = config720();
  const std::string path = tempPath("killed.mkv");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {  // the writer: 12 captures, then killed without closing the file
    auto w = mkv::MkvWriter::create(path, test::specFor(c, {}));
    if (!w.ok()) _exit(3);
    for (int k = 0; k < 12; ++k) {
      const auto f = framesFor(c, k);
      Capture cap;
      const std::int64_t t = captureTimeUs(c, k);
      cap.color = {f.color.data(), f.color.size(), 0, 0, 0, t};
      cap.depth = {reinterpret_cast<const std::uint8_t*>(f.depth.data()),
                   f.depth.size() * 2,
                   0,
                   0,
                   0,
                   t - 80};
      cap.ir = {
          reinterpret_cast<const std::uint8_t*>(f.ir.data()), f.ir.size() * 2, 0, 0, 0, t - 80};
      if (!(*w)->writeCapture(cap).ok()) _exit(4);
    }
    kill(getpid(), SIGKILL);
    _exit(5);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "writer exited with " << WEXITSTATUS(status);
  auto src = RecordedSource::open(path);
  ASSERT_TRUE(src.ok()) << src.error().message;
  EXPECT_FALSE((*src)->recording().segmentSizeKnown);
  PooledCapture pc;
  int n = 0;
  while ((*src)->next(pc) == ReadStatus::Ok) {
    const auto f = framesFor(c, n);
    ASSERT_EQ(pc.capture.color.size, f.color.size());
    EXPECT_EQ(0, std::memcmp(pc.capture.color.data, f.color.data(), f.color.size()));
    EXPECT_EQ(0, std::memcmp(pc.capture.depth.u16(), f.depth.data(), pc.capture.depth.size));
    ++n;
  }
  EXPECT_EQ(n, 11);  // every cluster but the one still pending when the writer died
  EXPECT_EQ((*src)->counters().corruptBlocks, 0u);
}

}  // namespace
}  // namespace nasion::hal
