// The version of this build, stamped at build time.
#pragma once

#include <string>

namespace mira::core {

// Semantic version, e.g. "0.1.0".
std::string Version();
// Short git sha of the source tree the binary was built from, or "unknown".
std::string GitSha();
// True when the tree had uncommitted changes to tracked files at build time.
bool GitDirty();
// "mira 0.1.0 (git 1234abcd5678, dirty)".
std::string VersionLine();
// The compiler and the libraries this binary was built with, one per line.
std::string BuildInfo();

}  // namespace mira::core
