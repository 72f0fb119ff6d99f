#include "K4aApi.hpp"

#include <dlfcn.h>

#include <cstdlib>

namespace nasion::hal::k4a {

namespace {
// The Azure Kinect SDK 1.4 installs libk4a.so.1.4 (package libk4a1.4); the development package
// adds libk4a.so.
constexpr const char* kSonames[] = {"libk4a.so.1.4", "libk4a.so"};
}  // namespace

core::Expected<Api> load(const std::string& path) {
  void* lib = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (lib == nullptr) {
    const char* why = dlerror();
    return core::makeError("libk4a: cannot load " + path + ": " + (why ? why : "unknown error"));
  }
  Api a;
  a.path = path;
  // dlsym returns void*; POSIX guarantees the conversion to a function pointer works.
#define NASION_K4A_RESOLVE(name)                                                           \
  a.name = reinterpret_cast<decltype(a.name)>(dlsym(lib, "k4a_" #name));                   \
  if (a.name == nullptr) {                                                                 \
    dlclose(lib);                                                                          \
    return core::makeError("libk4a: " + path +                                             \
                           " lacks k4a_" #name                                             \
                           " (not the Azure Kinect SDK 1.4 API); set NASION_K4A_LIBRARY"); \
  }
  NASION_K4A_FUNCTIONS(NASION_K4A_RESOLVE)
#undef NASION_K4A_RESOLVE
  return a;
}

core::Expected<const Api*> api() {
  static const core::Expected<Api> loaded = []() -> core::Expected<Api> {
    if (const char* p = std::getenv("NASION_K4A_LIBRARY"); p != nullptr && *p != '\0')
      return load(p);
    std::string tried;
    for (const char* name : kSonames) {
      auto a = load(name);
      if (a.ok()) return a;
      tried += (tried.empty() ? "" : "; ") + a.error().message;
    }
    return core::makeError(tried + " (install the Azure Kinect SDK 1.4 or set NASION_K4A_LIBRARY)");
  }();
  if (!loaded.ok()) return loaded.error();
  return &loaded.value();
}

}  // namespace nasion::hal::k4a
