#include "mira/core/version.h"

#include <curl/curl.h>
#include <fmt/format.h>
#include <openssl/opensslv.h>
#include <spdlog/version.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "mira/version_info.h"

namespace mira::core {

std::string Version() { return MIRA_VERSION; }
std::string GitSha() { return MIRA_GIT_SHA; }
bool GitDirty() { return MIRA_GIT_DIRTY; }

std::string VersionLine() {
  return "mira " + Version() + " (git " + GitSha() + (GitDirty() ? ", dirty)" : ")");
}

std::string BuildInfo() {
  std::string out = fmt::format("compiler: GCC {}.{}.{}, C++{}\n", __GNUC__, __GNUC_MINOR__,
                                __GNUC_PATCHLEVEL__, __cplusplus / 100 % 100);
#ifdef NDEBUG
  out += "build: optimised (NDEBUG)\n";
#else
  out += "build: debug\n";
#endif
  out += fmt::format("eigen {}.{}.{}\n", EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION,
                     EIGEN_MINOR_VERSION);
  out += fmt::format("spdlog {}.{}.{} (fmt {})\n", SPDLOG_VER_MAJOR, SPDLOG_VER_MINOR,
                     SPDLOG_VER_PATCH, FMT_VERSION);
  out += fmt::format("nlohmann-json {}.{}.{}\n", NLOHMANN_JSON_VERSION_MAJOR,
                     NLOHMANN_JSON_VERSION_MINOR, NLOHMANN_JSON_VERSION_PATCH);
  out += fmt::format("{}\n", curl_version());
  out += fmt::format("{}\n", OPENSSL_VERSION_TEXT);
  return out;
}

}  // namespace mira::core
