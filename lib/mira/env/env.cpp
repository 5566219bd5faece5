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

const std::vector<ParamField>& ParamFields() {
  static const std::vector<ParamField> kFields = {
      {"size", &EnvParams::size, nullptr, 0, false, 0.0, 64.0,
       "Grid or map size; 0 = the env's default"},
      {"rivers", &EnvParams::rivers, nullptr, 0, false, 0.0, 16.0,
       "lavacrossing: lava rivers; 0 = the env's default"},
      {"num_distractors", &EnvParams::num_distractors, nullptr, -1, false, -1.0, 64.0,
       "redball: distractor objects (0 = NoDists); distracted_doorkey: balls and boxes added; "
       "-1 = the env's default"},
      {"grey", nullptr, &EnvParams::grey, 0, false, 0.0, 0.0,
       "redball: grey distractors (BabyAI GoToRedBallGrey)"},
      {"slippery", nullptr, &EnvParams::slippery, 0, true, 0.0, 0.0,
       "frozenlake: slippery ice (the 1/3-1/3-1/3 rule)"},
      {"max_steps", &EnvParams::max_steps, nullptr, 0, false, 0.0, 1e7,
       "Step limit (MiniGrid: also its reward scale); 0 = the env's default"},
  };
  return kFields;
}

}  // namespace mira::env
