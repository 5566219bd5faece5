// An experiment loaded from YAML text written into a test's folder (for tests of the config
// layer and what reads it).
#pragma once

#include <string>
#include <vector>

#include "mira/experiment/experiment.h"
#include "support/process.h"

namespace mira::test {

inline experiment::Experiment LoadExperimentText(const TempDir& dir, const std::string& yaml,
                                                 const std::vector<std::string>& sets = {}) {
  WriteText(dir / "x.yaml", yaml);
  return experiment::LoadExperiment(dir / "x.yaml", sets);
}

}  // namespace mira::test
