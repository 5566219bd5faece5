// An experiment loaded from YAML text written into a test's folder (for tests of the config
// layer and what reads it).
#pragma once

#include <string>
#include <vector>

#include "mira/methods/experiment.h"
#include "support/process.h"

namespace mira::test {

inline methods::Experiment LoadExperimentText(const TempDir& dir, const std::string& yaml,
                                              const std::vector<std::string>& sets = {}) {
  WriteText(dir / "x.yaml", yaml);
  return methods::LoadExperiment(dir / "x.yaml", sets);
}

}  // namespace mira::test
