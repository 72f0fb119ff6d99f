// Where the appliance finds its data files: in the installed tree (the Debian package, or
// `cmake --install`) when the running executable is an installed one, else in the source tree it
// was built from. "Installed" is read off the executable's own place, not compiled in, so one
// build tree serves its tests and its package: <prefix>/bin/nasion is installed when
// <prefix>/share/nasion/board exists beside it.
#pragma once

#include <string>
#include <string_view>

namespace nasion::firmware {

struct InstallPaths {
  bool installed = false;
  std::string boardDir;  // board/<name>/cyclonedds.xml and nasion.yaml (the examples)
  std::string modelDir;  // the BlazeFace ONNX model
  std::string etcDir;    // installed only: /etc/nasion (<root>/etc/nasion under a scratch root)
};

// Resolves the paths for the executable at exePath (the real one: /proc/self/exe).
InstallPaths installPathsFor(const std::string& exePath);
// The running process's (resolved once).
const InstallPaths& installPaths();

// The BlazeFace model (tracking/landmarks/models in the source tree, share/nasion/models
// installed).
std::string blazeFaceModel();

// The Cyclone DDS configuration URI of a configuration that names no `dds.profile`:
// $CYCLONEDDS_URI when set (the systemd unit sets it), else the installed
// /etc/nasion/cyclonedds.xml when the executable is installed, else the board's profile
// (boardProfile, relative to board/). env is the value of CYCLONEDDS_URI (nullptr: not set).
std::string defaultDdsUri(const InstallPaths& paths, std::string_view boardProfile,
                          const char* env);

}  // namespace nasion::firmware
