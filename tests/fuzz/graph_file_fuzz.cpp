// Memory graph files: parsed, written back and parsed again (the same graph), summarised, and,
// for DoorKey graphs, prepared for training on DoorKey-5x5 (every level segment replayed).
// A bad file throws core::RuntimeError (or core::ConfigError from preparing); nothing else.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "fuzz/fuzz_util.h"
#include "mira/core/error.h"
#include "mira/memory/graph_file.h"
#include "mira/memory/segments.h"

namespace {

using namespace mira;

void Require(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fuzz::Quiet();
  const std::string text = fuzz::Input(data, size);
  try {
    (void)memory::ParseSnapshotInfo(text, "fuzz.json");
  } catch (const core::RuntimeError&) {
  }
  memory::GraphFile file;
  try {
    file = memory::ParseGraph(text, "fuzz.json");
  } catch (const core::RuntimeError&) {
    return 0;
  }
  // What a graph file holds writes back to a document that reads as the same graph.
  const std::string json = memory::GraphToJson(file.graph, file.env, file.snapshot);
  const memory::GraphFile again = memory::ParseGraph(json, "again.json");
  Require(again.env == file.env);
  Require(again.graph.Goals().size() == file.graph.Goals().size());
  Require(again.graph.Segments().size() == file.graph.Segments().size());
  Require(memory::GraphToJson(again.graph, again.env, again.snapshot) == json);
  (void)memory::GraphToDot(file.graph);
  (void)memory::GraphSummary(file.graph, file.env);

  if (file.env != "doorkey") return 0;
  env::EnvParams params;
  params.name = "doorkey";
  params.size = 5;
  try {
    memory::PrepareGraph(file.graph, params, "fuzz.json");
  } catch (const core::RuntimeError&) {
  } catch (const core::ConfigError&) {
  }
  return 0;
}
