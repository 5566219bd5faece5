#include "mira/env/env.h"

#include "mira/core/check.h"

namespace mira::env {

int ObsSize(ObsMode mode) {
  switch (mode) {
    case ObsMode::kSymbolic: return kSymbolicObsSize;
    case ObsMode::kRgb: return kRgbObsSize;
    case ObsMode::kIndex: return 1;
  }
  MIRA_CHECK(false, "unknown observation mode");
}

const char* ObsModeName(ObsMode mode) {
  switch (mode) {
    case ObsMode::kSymbolic: return "symbolic";
    case ObsMode::kRgb: return "rgb";
    case ObsMode::kIndex: return "index";
  }
  MIRA_CHECK(false, "unknown observation mode");
}

}  // namespace mira::env
