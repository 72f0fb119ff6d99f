#include "nasion/firmware/InstallPaths.hpp"

#include <filesystem>
#include <system_error>

namespace nasion::firmware {

namespace fs = std::filesystem;

InstallPaths installPathsFor(const std::string& exePath) {
  InstallPaths p;
  std::error_code ec;
  // <prefix>/bin/nasion -> <prefix>. The configuration is installed to /etc/nasion whatever the
  // prefix (board/CMakeLists.txt); a scratch root's <root>/usr has it in <root>/etc/nasion
  // (dpkg --root, a chroot seen from outside).
  const fs::path prefix = fs::path(exePath).parent_path().parent_path();
  const fs::path share = prefix / "share" / "nasion";
  if (!exePath.empty() && fs::is_directory(share / "board", ec)) {
    p.installed = true;
    p.boardDir = (share / "board").string();
    p.modelDir = (share / "models").string();
    const fs::path etc = prefix.filename() == "usr" ? prefix.parent_path() / "etc" : "/etc";
    p.etcDir = (etc / "nasion").string();
    return p;
  }
  p.boardDir = NASION_SOURCE_DIR "/board";
  p.modelDir = NASION_SOURCE_DIR "/tracking/landmarks/models";
  return p;
}

const InstallPaths& installPaths() {
  static const InstallPaths paths = [] {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    return installPathsFor(ec ? std::string() : exe.string());
  }();
  return paths;
}

std::string blazeFaceModel() {
  return installPaths().modelDir + "/face_detection_front_128x128_barracuda.onnx";
}

std::string defaultDdsUri(const InstallPaths& paths, std::string_view boardProfile,
                          const char* env) {
  if (env != nullptr && *env != '\0') return env;
  if (paths.installed) return "file://" + paths.etcDir + "/cyclonedds.xml";
  return "file://" + paths.boardDir + "/" + std::string(boardProfile);
}

}  // namespace nasion::firmware
