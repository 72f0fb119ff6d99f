// Runs the real `nasion` binary (path in argv[1]) and checks its exit codes and output.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace {

std::string g_binary;

struct CmdResult {
  int exitCode;
  std::string out;
};

CmdResult run(const std::string& args) {
  const std::string cmd = g_binary + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return {-1, ""};
  std::string out;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p) != nullptr) out += buf.data();
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

const std::string kFixture = std::string(NASION_TEST_DATA_DIR) + "/calibration/k4a-device-a.json";

TEST(Cli, HelpAndUnknownCommands) {
  EXPECT_EQ(run("--help").exitCode, 0);
  EXPECT_NE(run("--help").out.find("inspect"), std::string::npos);
  EXPECT_EQ(run("").exitCode, 2);
  const CmdResult r = run("frobnicate");
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.out.find("unknown command 'frobnicate'"), std::string::npos);
  EXPECT_EQ(run("inspect --help").exitCode, 0);
  EXPECT_EQ(run("bench --help").exitCode, 0);
}

TEST(Cli, Version) {
  const CmdResult v = run("--version");
  EXPECT_EQ(v.exitCode, 0);
  ASSERT_GT(v.out.size(), 8u);
  EXPECT_EQ(v.out.rfind("nasion ", 0), 0u) << v.out;  // "nasion <project version>"
  EXPECT_TRUE(v.out[7] >= '0' && v.out[7] <= '9') << v.out;
}

// The subcommands a --help lists (the names under "Subcommands:").
std::vector<std::string> helpSubcommands(const std::string& help) {
  std::vector<std::string> names;
  std::istringstream in(help.substr(std::min(help.size(), help.find("Subcommands:"))));
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line) && line.rfind("  ", 0) == 0) {
    std::istringstream w(line);
    std::string name;
    w >> name;
    names.push_back(name);
  }
  return names;
}

// README.md's command table (the block under "## The `nasion` command") names exactly the
// commands and benchmarks `nasion --help` and `nasion bench --help` list: none missing (as
// EverySubcommandHasHelpAndTheReadmeListsIt checks too) and none stale.
TEST(Cli, HelpAgreesWithTheReadmeCommandTable) {
  std::ifstream readme(std::string(NASION_SOURCE_DIR) + "/README.md");
  ASSERT_TRUE(readme.good());
  std::vector<std::string> commands, benches;
  bool inSection = false, inBlock = false;
  for (std::string line; std::getline(readme, line);) {
    if (line.rfind("## ", 0) == 0) inSection = line == "## The `nasion` command";
    if (!inSection) continue;
    if (line.rfind("```", 0) == 0) inBlock = !inBlock;
    if (!inBlock || line.rfind("nasion ", 0) != 0) continue;
    std::istringstream w(line.substr(7));
    std::string cmd, sub;
    w >> cmd >> sub;
    if (cmd.rfind("--", 0) == 0) continue;  // nasion --version
    if (cmd == "bench") {
      benches.push_back(sub);
      if (std::find(commands.begin(), commands.end(), cmd) != commands.end()) continue;
    }
    commands.push_back(cmd);
  }
  const CmdResult top = run("--help");
  ASSERT_EQ(top.exitCode, 0);
  std::vector<std::string> listed = helpSubcommands(top.out);
  std::sort(listed.begin(), listed.end());
  std::sort(commands.begin(), commands.end());
  EXPECT_EQ(commands, listed) << "README.md's command table vs nasion --help";
  const CmdResult bench = run("bench --help");
  ASSERT_EQ(bench.exitCode, 0);
  std::vector<std::string> benchListed = helpSubcommands(bench.out);
  std::sort(benchListed.begin(), benchListed.end());
  std::sort(benches.begin(), benches.end());
  EXPECT_EQ(benches, benchListed) << "README.md's bench lines vs nasion bench --help";
}

TEST(Cli, InspectCalibrationJson) {
  const CmdResult r = run("inspect " + kFixture + " --json");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["kind"], "calibration");
  EXPECT_EQ(doc["serial"], "000123412312");
  ASSERT_EQ(doc["depth"].size(), 5u);
  ASSERT_EQ(doc["color"].size(), 6u);
  const auto& nfov = doc["depth"][1];
  EXPECT_EQ(nfov["mode"], "NFOV_UNBINNED");
  EXPECT_EQ(nfov["width"], 640);
  EXPECT_DOUBLE_EQ(nfov["fx"].get<double>(), 0.4925 * 1024);
  EXPECT_DOUBLE_EQ(nfov["cx"].get<double>(), 0.5031 * 1024 - 192 - 0.5);
  EXPECT_EQ(nfov["valid_fraction"], 1.0);
  EXPECT_LT(nfov["roundtrip_max_px"].get<double>(), 1e-6);
  const auto& c1080 = doc["color"][1];
  EXPECT_EQ(c1080["mode"], "1080P");
  EXPECT_DOUBLE_EQ(c1080["cy"].get<double>(), 0.5071 * 1440 - 180 - 0.5);
}

TEST(Cli, InspectTextAndBadFiles) {
  const CmdResult text = run("inspect " + kFixture);
  ASSERT_EQ(text.exitCode, 0);
  EXPECT_NE(text.out.find("NFOV_UNBINNED"), std::string::npos);
  const CmdResult missing = run("inspect /nonexistent/cal.json");
  EXPECT_EQ(missing.exitCode, 1);
  EXPECT_NE(missing.out.find("/nonexistent/cal.json: cannot open"), std::string::npos);
  const std::string bad = ::testing::TempDir() + "/nasion-bad-cal.json";
  FILE* f = std::fopen(bad.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs("{\"CalibrationInformation\": {\"Cameras\": []}}", f);
  std::fclose(f);
  const CmdResult r = run("inspect " + bad);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.out.find(bad + ": CalibrationInformation.Cameras: no camera with Location"),
            std::string::npos)
      << r.out;
  std::remove(bad.c_str());
}

TEST(Cli, InspectRecording) {
  const std::string mkv = std::string(NASION_TEST_DATA_DIR) + "/mkv/color-imu-trigger.mkv";
  const CmdResult r = run("inspect " + mkv + " --json");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["kind"], "recording");
  EXPECT_EQ(doc["fps"], 30);
  EXPECT_EQ(doc["frame_count"], 4);
  EXPECT_EQ(doc["color"]["format"], "MJPG");
  EXPECT_EQ(doc["color"]["resolution"], "720P");
  EXPECT_EQ(doc["sync_mode"], "MASTER");
  EXPECT_EQ(doc["serial"], "000123412312");
  EXPECT_EQ(doc["imu_samples"], 4);
  EXPECT_EQ(doc["custom_tracks"][0]["name"], "TMS_TRIGGER");
  EXPECT_EQ(doc["custom_tracks"][0]["blocks"], 4);
  EXPECT_EQ(doc["tracks"][0]["fourcc"], "MJPG");
  EXPECT_DOUBLE_EQ(doc["calibration"]["color"]["fx"].get<double>(), 0.4781 * 1280);
  EXPECT_EQ(doc["finalized"], true);
  const CmdResult text = run("inspect " + mkv);
  EXPECT_EQ(text.exitCode, 0);
  EXPECT_NE(text.out.find("custom track TMS_TRIGGER: 4 blocks"), std::string::npos) << text.out;
  const std::string cut = std::string(NASION_TEST_DATA_DIR) + "/mkv/cut-in-header.mkv";
  const CmdResult bad = run("inspect " + cut);
  EXPECT_EQ(bad.exitCode, 1);
  EXPECT_NE(bad.out.find(cut + ": truncated at offset 1500"), std::string::npos) << bad.out;
}

// ---- bad input: every subcommand ends with a message naming the file and exit 1, never a
// signal (run under the ASan build too: the asan preset runs this unit test). ----------------

namespace fs = std::filesystem;
const std::string kData = NASION_TEST_DATA_DIR;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void spit(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// A session directory from the fixtures (two tiny recordings, the example rig, a small PHM).
std::string session(const std::string& name) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("nasion-cli-" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::copy_file(kData + "/mkv/color-imu-trigger.mkv", dir / "master.mkv");
  fs::copy_file(kData + "/mkv/color-subordinate.mkv", dir / "subordinate.mkv");
  fs::copy_file(kData + "/rig/rig-example.json", dir / "rig.json");
  fs::copy_file(kData + "/phm/small-head.phm", dir / "subject.phm");
  return dir.string();
}

void expectRefused(const std::string& args, const std::string& want) {
  const CmdResult r = run(args);
  EXPECT_EQ(r.exitCode, 1) << args << "\n" << r.out;  // -1: killed by a signal
  EXPECT_NE(r.out.find(want), std::string::npos) << args << "\n" << r.out;
}

TEST(CliBadInput, ACalibrationOfAnotherSensorSizeNamesTheRecordingAndField) {
  // Once std::bad_variant_access out of `nasion run`: the depth camera's SensorHeight is not
  // the Kinect's 1024, so no depth mode has intrinsics.
  const std::string dir = session("bad-cal");
  std::string mkv = slurp(dir + "/master.mkv");
  const std::size_t at = mkv.find("\"SensorHeight\": 1024");
  ASSERT_NE(at, std::string::npos);
  mkv.replace(at, 20, "\"SensorHeight\": 1000");  // the same length: offsets unchanged
  spit(dir + "/master.mkv", mkv);
  const std::string want = dir +
                           "/master.mkv: calibration: depth camera: SensorWidth x SensorHeight is "
                           "1024x1000, expected 1024x1024";
  expectRefused("run --replay " + dir + " --fast --quiet", want);
  expectRefused("track " + dir + " --out " + dir + "/poses.csv", want);
}

TEST(CliBadInput, AHeadModelThatIsADirectoryOrHasNoSurface) {
  const std::string dir = session("bad-phm");
  fs::remove(dir + "/subject.phm");
  fs::create_directory(dir + "/subject.phm");  // once std::bad_alloc
  expectRefused("track " + dir + " --out " + dir + "/poses.csv",
                dir + "/subject.phm: is a directory");
  expectRefused("run --replay " + dir + " --fast --quiet", dir + "/subject.phm: is a directory");
  fs::remove(dir + "/subject.phm");
  fs::copy_file(kData + "/phm/seed.phm", dir + "/subject.phm");  // well formed, no surface
  expectRefused("run --replay " + dir + " --fast --quiet",
                dir + "/subject.phm: unusable head model: ");
}

TEST(CliBadInput, ARigOfOtherDevicesOrSwappedRoles) {
  const std::string dir = session("swapped");
  fs::remove(dir + "/master.mkv");
  fs::remove(dir + "/subordinate.mkv");
  fs::copy_file(kData + "/mkv/color-subordinate.mkv", dir + "/master.mkv");
  fs::copy_file(kData + "/mkv/color-imu-trigger.mkv", dir + "/subordinate.mkv");
  expectRefused("run --replay " + dir + " --fast --quiet",
                dir + "/rig.json: master.serial and subordinate.serial are swapped");
  std::string rig = slurp(kData + "/rig/rig-example.json");
  rig.replace(rig.find("355.0"), 5, "35.00");  // a baseline of 35 mm
  spit(dir + "/rig.json", rig);
  expectRefused("track " + dir + " --out " + dir + "/poses.csv",
                dir + "/rig.json: ref_T_sub.t_mm: baseline 35.022");
}

TEST(CliBadInput, ARecordingAlongsideThatCannotBeMadeOrWouldOverwriteTheReplay) {
  const std::string dir = session("record-bad");
  spit(dir + "/a-file", "x");
  expectRefused("run --replay " + dir + " --fast --quiet --record " + dir + "/a-file/rec",
                "output.record: " + dir + "/a-file/rec: ");
  expectRefused("run --replay " + dir + " --fast --quiet --record " + dir,
                "output.record: " + dir + " is the session being replayed");
  EXPECT_TRUE(fs::exists(dir + "/master.mkv"));
  EXPECT_EQ(fs::file_size(dir + "/master.mkv"),
            fs::file_size(kData + "/mkv/color-imu-trigger.mkv"));
}

TEST(CliBadInput, EvalRefusesWhatItCannotAlign) {
  const std::string dir = ::testing::TempDir();
  std::string rows = "t_us,seq,valid,status,tx_mm,ty_mm,tz_mm,qw,qx,qy,qz\n";
  for (int k = 0; k < 20; ++k)
    rows += std::to_string(k * 33'333) + "," + std::to_string(k) + ",1,TRACKING,1,2," +
            std::to_string(700 + k) + ",1,0,0,0\n";
  spit(dir + "/nasion-ref.csv", rows);
  // One row a year later: the alignment's grid once asked for 16 GB.
  spit(dir + "/nasion-est.csv", rows + "31536000000000,20,1,TRACKING,1,2,700,1,0,0,0\n");
  expectRefused("eval " + dir + "/nasion-est.csv " + dir + "/nasion-ref.csv --align",
                "alignment: the poses span 31536000");
  // Six rows: once the 1e30 placeholder printed as the result.
  std::string few = "t_us,seq,valid,status,tx_mm,ty_mm,tz_mm,qw,qx,qy,qz\n";
  for (int k = 0; k < 6; ++k) few += std::to_string(k * 33'333) + ",0,1,TRACKING,1,2,3,1,0,0,0\n";
  spit(dir + "/nasion-few.csv", few);
  expectRefused("eval " + dir + "/nasion-few.csv " + dir + "/nasion-ref.csv --align",
                "6 estimated and 20 reference poses, at least 10");
}

TEST(CliBadInput, ADuplicateConfigKeyAndATruncatedRecording) {
  expectRefused("run --config " + kData + "/config/regression-duplicate-key.yaml",
                "key 'tracker.iterations': appears twice, on line 3 and line 4");
  const std::string cut = ::testing::TempDir() + "/nasion-cut.mkv";
  const std::string mkv = slurp(kData + "/mkv/color-imu-trigger.mkv");
  spit(cut, mkv.substr(0, mkv.size() * 6 / 10));
  expectRefused("inspect " + cut,
                cut + ": truncated at offset " + std::to_string(mkv.size() * 6 / 10));
  expectRefused("inspect " + ::testing::TempDir(), ::testing::TempDir());
}

TEST(Cli, LandmarksJson) {
  const std::string face = std::string(NASION_TEST_DATA_DIR) + "/faces/astronaut.png";
  const CmdResult r = run("landmarks " + face + " --json");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  const auto doc = nlohmann::json::parse(r.out);
  ASSERT_EQ(doc["images"].size(), 1u);
  const auto& img = doc["images"][0];
  EXPECT_EQ(img["width"], 512);
  ASSERT_EQ(img["faces"].size(), 1u);
  EXPECT_EQ(img["faces"][0]["points"].size(), 68u);
  EXPECT_GT(img["faces"][0]["score"].get<double>(), 0.5);
  const double noseX = img["faces"][0]["points"][30][0];
  EXPECT_GT(noseX, img["faces"][0]["box"]["x"].get<double>());
  const CmdResult missing = run("landmarks /nonexistent.png");
  EXPECT_EQ(missing.exitCode, 1);
  EXPECT_NE(missing.out.find("/nonexistent.png"), std::string::npos);
  EXPECT_EQ(run("landmarks").exitCode, 2);
}

// Photographs in poor light, and small: the box's detector (BlazeFace, its contrast-equalised
// retry, then dlib HOG) finds the face where dlib's HOG alone finds nothing, and the points agree
// with the well-lit photograph's. A file name with a quote stays valid JSON.
TEST(Cli, LandmarksInPoorLightAndSmall) {
  const cv::Mat lit = cv::imread(std::string(NASION_TEST_DATA_DIR) + "/faces/astronaut.png");
  ASSERT_FALSE(lit.empty());
  const auto nose = [](const std::string& path) {
    const CmdResult r = run("landmarks '" + path + "' --json");
    EXPECT_EQ(r.exitCode, 0) << r.out;
    const auto doc = nlohmann::json::parse(r.out);
    const auto& faces = doc["images"][0]["faces"];
    EXPECT_EQ(faces.size(), 1u) << path;
    return faces.empty() ? std::array<double, 2>{-1e9, -1e9}
                         : std::array<double, 2>{faces[0]["points"][30][0].get<double>(),
                                                 faces[0]["points"][30][1].get<double>()};
  };
  const std::string dir = ::testing::TempDir() + "/nasion-cli-dark";
  std::filesystem::create_directories(dir);
  const std::string litPath = dir + "/lit.png";
  ASSERT_TRUE(cv::imwrite(litPath, lit));
  const auto ref = nose(litPath);
  struct Case {
    const char* name;
    double gain, noise, scale;
  };
  for (const Case& c : {Case{"dark\"quoted\".png", 0.05, 0, 1}, Case{"dark-noisy.png", 0.15, 12, 1},
                        Case{"small.png", 1, 0, 0.25}, Case{"small-dark.png", 0.25, 0, 0.25}}) {
    SCOPED_TRACE(c.name);
    cv::Mat img;
    lit.convertTo(img, CV_32FC3, c.gain);
    if (c.noise > 0) {
      cv::Mat n(img.size(), img.type());
      cv::setRNGSeed(7);
      cv::randn(n, 0, c.noise);
      img += n;
    }
    if (c.scale != 1) cv::resize(img, img, {}, c.scale, c.scale, cv::INTER_AREA);
    img.convertTo(img, CV_8UC3);
    const std::string path = dir + "/" + c.name;
    ASSERT_TRUE(cv::imwrite(path, img));
    const auto p = nose(path);
    EXPECT_NEAR(p[0] / c.scale, ref[0], 6.0);
    EXPECT_NEAR(p[1] / c.scale, ref[1], 6.0);
  }
  // dlib's HOG alone: the very dark photograph has no face for it (why the box's detector leads).
  const CmdResult hog = run("landmarks '" + dir + "/dark\"quoted\".png' --detector hog");
  EXPECT_EQ(hog.exitCode, 0) << hog.out;
  EXPECT_NE(hog.out.find("0 face(s)"), std::string::npos) << hog.out;
}

TEST(Cli, BenchPrintsFigures) {
  const CmdResult r = run("bench core --iterations 1000");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(r.out.find("ns/call"), std::string::npos);
  EXPECT_EQ(run("bench core --iterations 0").exitCode, 2);
  EXPECT_EQ(run("bench").exitCode, 2);
  const CmdResult jpeg = run("bench jpeg --iterations 1");
  ASSERT_EQ(jpeg.exitCode, 0) << jpeg.out;
  EXPECT_NE(jpeg.out.find("ROI 512x512"), std::string::npos);
  const CmdResult playback = run("bench playback --iterations 10 --dir " + ::testing::TempDir());
  ASSERT_EQ(playback.exitCode, 0) << playback.out;
  EXPECT_NE(playback.out.find("captures/s"), std::string::npos);
  const CmdResult dds = run("bench dds --iterations 100");
  ASSERT_EQ(dds.exitCode, 0) << dds.out;
  EXPECT_NE(dds.out.find("publish -> receive latency"), std::string::npos) << dds.out;
}

}  // namespace

// The subcommands a `--help` lists (the lines after "Subcommands:").
std::vector<std::string> subcommands(const std::string& help) {
  std::vector<std::string> names;
  std::istringstream in(help.substr(help.find("Subcommands:") + 12));
  std::string line;
  while (std::getline(in, line)) {
    if (line.size() < 3 || line[0] != ' ' || line[2] == ' ') continue;
    names.push_back(line.substr(2, line.find(' ', 2) - 2));
  }
  return names;
}

TEST(Cli, EverySubcommandHasHelpAndTheReadmeListsIt) {
  std::ifstream f(std::string(NASION_SOURCE_DIR) + "/README.md");
  ASSERT_TRUE(f);
  std::stringstream readme;
  readme << f.rdbuf();
  const std::string text = readme.str();
  const CmdResult top = run("--help");
  std::vector<std::string> commands;
  for (const std::string& c : subcommands(top.out)) {
    if (c != "bench") commands.push_back(c);
  }
  ASSERT_GE(commands.size(), 7u) << top.out;
  const CmdResult bench = run("bench --help");
  for (const std::string& b : subcommands(bench.out)) commands.push_back("bench " + b);
  ASSERT_GE(commands.size(), 15u) << bench.out;
  for (const std::string& c : commands) {
    const CmdResult help = run(c + " --help");
    EXPECT_EQ(help.exitCode, 0) << c << "\n" << help.out;
    EXPECT_NE(help.out.find("Usage: nasion " + c), std::string::npos) << help.out;
    EXPECT_EQ(help.out.find("%%"), std::string::npos) << c << " --help shows a literal %%";
    EXPECT_NE(text.find("\nnasion " + c + " "), std::string::npos)
        << "README.md lists no `nasion " << c << "` line";
  }
}

TEST(Cli, UsageErrorsExitTwoNamingTheFlag) {
  struct Case {
    const char* args;
    const char* expect;
  };
  const Case cases[] = {
      {"run", "--replay"},
      {"run --replay x --config y", "--config"},
      {"run --replay x --domain 300", "--domain"},
      {"run --replay x --duration-s -1", "--duration-s"},
      {"run --replay x --fats", "--fats"},
      {"track /tmp/s", "--out"},
      {"track /tmp/s --out p.csv --method kalman", "--method"},
      {"track /tmp/s --out p.csv --subset nose", "--subset"},
      {"track /tmp/s --out p.csv --detector eyes", "--detector"},
      {"track /tmp/s --out p.csv --landmark-sigma-px 0", "--landmark-sigma-px"},
      {"eval a.csv", "REFERENCE"},
      {"eval a.csv b.csv --max-offset-ms 70000", "--max-offset-ms"},
      {"echo frob", "frob"},
      {"echo --count 0", "--count"},
      {"echo --timeout-s -1", "--timeout-s"},
      {"inspect", "FILE"},
      {"inspect a.json --yaml", "--yaml"},
      {"landmarks a.png --upsample x", "--upsample"},
      {"bench accuracy --subjects 0", "--subjects"},
      {"bench speed --duration-s 0", "--duration-s"},
      {"bench frob", "frob"},
  };
  for (const Case& c : cases) {
    const CmdResult r = run(c.args);
    EXPECT_EQ(r.exitCode, 2) << c.args << "\n" << r.out;
    EXPECT_NE(r.out.find(c.expect), std::string::npos) << c.args << "\n" << r.out;
  }
  const CmdResult keys = run("run --print-config-keys");
  EXPECT_EQ(keys.exitCode, 0);
  EXPECT_NE(keys.out.find("| `state.max_coast_s` |"), std::string::npos) << keys.out;
}

// A real stereo pair (OpenCV's stereo_calib images, tests/data/stereo-opencv): 13 pairs of a
// 9x6 chessboard. OpenCV's sample finds the right camera 3.33 squares to the left; the detector
// returns some views' grids from the other end, and taking corner 0 by the image's top-left once
// paired mismatched corners (RMS 39 px, baseline 342 mm): the end square's colour decides now.
TEST(Cli, StereoCalibrationOfRealImages) {
  const std::string dir = std::string(NASION_TEST_DATA_DIR) + "/stereo-opencv";
  const std::string out = ::testing::TempDir() + "/nasion-cli-stereo-real.json";
  const CmdResult r = run("calibrate --left '" + dir + "/left*.jpg' --right '" + dir +
                          "/right*.jpg' --board chessboard:9x6:25 --out " + out);
  ASSERT_EQ(r.exitCode, 0) << r.out;
  std::ifstream in(out);
  const auto doc = nlohmann::json::parse(in);
  EXPECT_EQ(doc["views_used"], 13);
  EXPECT_LT(doc["rms_px"].get<double>(), 0.5);
  const auto& T = doc["T_mm"];
  EXPECT_NEAR(T[0].get<double>() / 25.0, -3.33, 0.05) << "squares";
  EXPECT_LT(std::abs(T[1].get<double>()) + std::abs(T[2].get<double>()), 0.1 * 25.0);
  const auto& R = doc["R"];
  EXPECT_GT(R[0].get<double>() + R[4].get<double>() + R[8].get<double>(), 2.99)
      << "nearly parallel";
  for (const char* cam : {"left", "right"}) {
    EXPECT_NEAR(doc[cam]["fx"].get<double>(), 535.0, 15.0) << cam;
    EXPECT_NEAR(doc[cam]["cx"].get<double>(), 330.0, 25.0) << cam;
  }
  // Images of two sizes: refused, naming both files.
  const std::string mixed = ::testing::TempDir() + "/nasion-cli-stereo-mixed";
  std::filesystem::create_directories(mixed);
  for (const char* side : {"left", "right"}) {
    ASSERT_TRUE(
        cv::imwrite(mixed + "/" + side + "1.png", cv::Mat(48, 64, CV_8UC1, cv::Scalar(128))));
    ASSERT_TRUE(
        cv::imwrite(mixed + "/" + side + "2.png", cv::Mat(24, 32, CV_8UC1, cv::Scalar(128))));
  }
  const CmdResult bad = run("calibrate --left '" + mixed + "/left*.png' --right '" + mixed +
                            "/right*.png' --board chessboard:9x6:25 --out " + out + ".mixed");
  EXPECT_EQ(bad.exitCode, 1) << bad.out;
  EXPECT_NE(bad.out.find("left2.png is 32x24 but " + mixed + "/left1.png is 64x48"),
            std::string::npos)
      << bad.out;
}

TEST(Cli, CalibrateRefusesBadUsageAndMissingRecordings) {
  EXPECT_EQ(run("calibrate --help").exitCode, 0);
  const CmdResult spec = run("calibrate /tmp --board charuco:8x6 --out /tmp/x.json");
  EXPECT_EQ(spec.exitCode, 2);
  EXPECT_NE(spec.out.find("charuco:COLSxROWS:SQUARE_MM:MARKER_MM"), std::string::npos) << spec.out;
  EXPECT_EQ(run("calibrate --left 'a*.png' --board chessboard:9x6:25 --out /tmp/x.json").exitCode,
            2);
  const CmdResult missing =
      run("calibrate /nonexistent-session --board charuco:8x6:40:30 --out /tmp/x.json");
  EXPECT_EQ(missing.exitCode, 1);
  EXPECT_NE(missing.out.find("/nonexistent-session/master.mkv"), std::string::npos) << missing.out;
  const CmdResult noImages =
      run("calibrate --left '/nonexistent/*.png' --right '/nonexistent/*.png' --board "
          "chessboard:9x6:25 --out /tmp/x.json");
  EXPECT_EQ(noImages.exitCode, 1);
  EXPECT_NE(noImages.out.find("no files match"), std::string::npos) << noImages.out;
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (argc < 2) {
    std::fprintf(stderr, "usage: test_firmware.cli PATH_TO_NASION\n");
    return 2;
  }
  g_binary = argv[1];
  return RUN_ALL_TESTS();
}

TEST(Cli, SynthRejectsBadOptionsNamingThem) {
  struct Case {
    const char* args;
    const char* expect;
  };
  const Case cases[] = {
      {"synth --out /tmp/x --distance-mm 2000", "--distance-mm"},
      {"synth --out /tmp/x --preset dance", "--preset"},
      {"synth --out /tmp/x --subordinate-pose 1,2,3", "--subordinate-pose"},
      {"synth --out /tmp/x --subordinate-pose 5,0,0,0,0,0", "--subordinate-pose"},
      {"synth --out /tmp/x --rig-bump 2:0.5", "--rig-bump"},
      {"synth --out /tmp/x --rig-bump 2:0.5,1:2", "--rig-bump"},
      {"synth --out /tmp/x --rig-bump 2:45:0", "--rig-bump"},
      {"synth --out /tmp/x --preset calibration --rig-bump 2:0.5:0", "--rig-bump"},
      {"synth --out /tmp/x --preset calibration --board chess:9x6", "--board"},
      {"synth --out /tmp/x --color 4k", "--color"},
      {"synth --out /tmp/x --jpeg-quality 101", "--jpeg-quality"},
      {"synth --out /tmp/x --occlusion 1", "--occlusion"},
      {"synth --out /tmp/x --drop camera:1:2", "--drop"},
      {"synth --out /tmp/x --depth-noise-a-mm abc", "--depth-noise-a-mm"},
      {"synth --out /tmp/x --subject -3", "--subject"},
      {"synth --distance-mm 700", "--out"},
      {"synth --out /tmp/x --frobnicate 1", "--frobnicate"},
  };
  for (const Case& c : cases) {
    const CmdResult r = run(c.args);
    EXPECT_EQ(r.exitCode, 2) << c.args << "\n" << r.out;
    EXPECT_NE(r.out.find(c.expect), std::string::npos) << c.args << "\n" << r.out;
  }
  const CmdResult help = run("synth --help");
  EXPECT_EQ(help.exitCode, 0);
  for (const char* opt :
       {"--out", "--preset", "--subject", "--seed", "--color", "--distance-mm", "--duration-s",
        "--depth-noise-a-mm", "--depth-skin-bias-mm", "--flying-probability", "--jpeg-quality",
        "--motion-blur-ms", "--occlusion", "--drop", "--reference"})
    EXPECT_NE(help.out.find(opt), std::string::npos) << opt;
}
