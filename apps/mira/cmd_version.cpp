// mira version: the version, the source it was built from, and the libraries it uses.
#include <cstdio>

#include "cli.h"
#include "mira/core/version.h"

namespace mira::app {

void RegisterVersion(CLI::App& app, const GlobalOptions&, VerbRun& run) {
  CLI::App* cmd = app.add_subcommand("version", "Print the version, git sha and library versions");
  cmd->callback([&run] {
    run = [] {
      std::printf("%s\n%s", core::VersionLine().c_str(), core::BuildInfo().c_str());
      return kExitOk;
    };
  });
}

}  // namespace mira::app
