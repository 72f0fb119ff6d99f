#include "nasion/firmware/InstallPaths.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace nasion::firmware {
namespace {

namespace fs = std::filesystem;

// A scratch tree laid out as `cmake --install` / the Debian package lay it out.
fs::path scratch(const std::string& name) {
  const char* tmp = std::getenv("TEST_TMPDIR");
  fs::path d = fs::path(tmp != nullptr ? tmp : "/tmp") /
               ("nasion-installpaths-" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  return d;
}

void layOut(const fs::path& prefix) {
  fs::create_directories(prefix / "bin");
  fs::create_directories(prefix / "share/nasion/board/loopback");
  std::ofstream(prefix / "bin/nasion") << "";
}

TEST(InstallPaths, AnExecutableUnderUsrIsInstalledWithItsConfigurationInEtc) {
  const fs::path root = scratch("root");  // as `dpkg --root`: <root>/usr, <root>/etc
  layOut(root / "usr");
  const InstallPaths p = installPathsFor((root / "usr/bin/nasion").string());
  EXPECT_TRUE(p.installed);
  EXPECT_EQ(p.boardDir, (root / "usr/share/nasion/board").string());
  EXPECT_EQ(p.modelDir, (root / "usr/share/nasion/models").string());
  EXPECT_EQ(p.etcDir, (root / "etc/nasion").string());
}

TEST(InstallPaths, AnotherPrefixHasItsConfigurationInEtcNasion) {
  const fs::path prefix = scratch("opt-nasion");  // cmake --install --prefix /opt/nasion
  layOut(prefix);
  const InstallPaths p = installPathsFor((prefix / "bin/nasion").string());
  EXPECT_TRUE(p.installed);
  EXPECT_EQ(p.boardDir, (prefix / "share/nasion/board").string());
  EXPECT_EQ(p.etcDir, "/etc/nasion");
}

TEST(InstallPaths, ABuildTreeUsesTheSourceTree) {
  const fs::path tree = scratch("build");  // firmware/cli/nasion, no share/nasion beside it
  fs::create_directories(tree / "firmware/cli");
  const InstallPaths p = installPathsFor((tree / "firmware/cli/nasion").string());
  EXPECT_FALSE(p.installed);
  EXPECT_EQ(p.boardDir, NASION_SOURCE_DIR "/board");
  EXPECT_TRUE(fs::exists(p.boardDir + "/loopback/cyclonedds.xml"));
  EXPECT_TRUE(fs::exists(p.modelDir + "/face_detection_front_128x128_barracuda.onnx"));
  EXPECT_TRUE(p.etcDir.empty());
  // This test binary is a build tree's too.
  EXPECT_FALSE(installPaths().installed);
  EXPECT_TRUE(fs::exists(blazeFaceModel()));
}

TEST(InstallPaths, TheDdsProfileIsTheEnvironmentsThenTheInstalledOneThenTheBoards) {
  InstallPaths built;
  built.boardDir = "/src/board";
  InstallPaths installed;
  installed.installed = true;
  installed.boardDir = "/usr/share/nasion/board";
  installed.etcDir = "/etc/nasion";
  EXPECT_EQ(defaultDdsUri(installed, "raspberry-pi-5/cyclonedds.xml", "file:///x.xml"),
            "file:///x.xml");
  EXPECT_EQ(defaultDdsUri(built, "loopback/cyclonedds.xml", "file:///x.xml"), "file:///x.xml");
  EXPECT_EQ(defaultDdsUri(installed, "raspberry-pi-5/cyclonedds.xml", nullptr),
            "file:///etc/nasion/cyclonedds.xml");
  EXPECT_EQ(defaultDdsUri(installed, "raspberry-pi-5/cyclonedds.xml", ""),
            "file:///etc/nasion/cyclonedds.xml");
  EXPECT_EQ(defaultDdsUri(built, "loopback/cyclonedds.xml", nullptr),
            "file:///src/board/loopback/cyclonedds.xml");
}

}  // namespace
}  // namespace nasion::firmware
