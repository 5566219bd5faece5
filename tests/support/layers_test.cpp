// The layering of lib/mira (docs/architecture.md): a layer includes only itself and the layers
// below it, so the library has no include loops and each piece can be read with what is under it
// alone; Eigen stays inside nn/ (core/version.cpp only prints its version).
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

// Lowest first: the order of docs/architecture.md's layer table.
const std::vector<std::string> kLayers = {"core",       "env",     "nn",     "rl",
                                          "memory",     "shaping", "skills", "llm",
                                          "experiment", "methods", "run",    "report"};

int LayerIndex(const std::string& name) {
  for (size_t i = 0; i < kLayers.size(); ++i) {
    if (kLayers[i] == name) return static_cast<int>(i);
  }
  return -1;
}

// The layers `text` (a source of layer `layer`) includes against the order, as
// "<layer> includes <other>" lines, and Eigen includes where `eigen_allowed` is false.
std::vector<std::string> Violations(const std::string& layer, const std::string& text,
                                    bool eigen_allowed) {
  std::vector<std::string> out;
  const int own = LayerIndex(layer);
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.rfind("#include", 0) != 0) continue;
    if (line.find("<Eigen/") != std::string::npos && !eigen_allowed) {
      out.push_back(layer + " includes Eigen");
    }
    const size_t at = line.find("\"mira/");
    if (at == std::string::npos) continue;
    const size_t from = at + 6;
    const size_t slash = line.find('/', from);
    if (slash == std::string::npos) continue;  // e.g. "mira/version_info.h", generated
    const std::string other = line.substr(from, slash - from);
    const int index = LayerIndex(other);
    if (index < 0) {
      out.push_back(layer + " includes unknown layer " + other);
    } else if (index > own) {
      out.push_back(layer + " includes " + other);
    }
  }
  return out;
}

}  // namespace

TEST_CASE("the layer check finds an upward include and Eigen outside nn", "[meta][layers]") {
  CHECK(Violations("memory", "#include \"mira/core/error.h\"\n#include \"mira/env/env.h\"\n", false)
            .empty());
  CHECK(Violations("memory", "#include \"mira/llm/client.h\"\n", false) ==
        std::vector<std::string>{"memory includes llm"});
  CHECK(Violations("run", "#include \"mira/widgets/a.h\"\n", false) ==
        std::vector<std::string>{"run includes unknown layer widgets"});
  CHECK(Violations("shaping", "#include <Eigen/Dense>\n", false) ==
        std::vector<std::string>{"shaping includes Eigen"});
  CHECK(Violations("nn", "#include <Eigen/Dense>\n", true).empty());
}

TEST_CASE("no layer of lib/mira includes a layer above it", "[meta][layers]") {
  const fs::path lib = fs::path(MIRA_SOURCE_DIR) / "lib" / "mira";
  std::vector<std::string> violations;
  std::vector<int> files(kLayers.size(), 0);
  for (const auto& entry : fs::recursive_directory_iterator(lib)) {
    if (!entry.is_regular_file()) continue;
    const std::string ext = entry.path().extension().string();
    if (ext != ".h" && ext != ".cpp") continue;
    const fs::path rel = fs::relative(entry.path(), lib);
    const std::string layer = rel.begin()->string();
    INFO(rel.string());
    REQUIRE(LayerIndex(layer) >= 0);  // every folder of lib/mira is a layer of the table
    ++files[LayerIndex(layer)];
    std::ifstream in(entry.path());
    std::stringstream text;
    text << in.rdbuf();
    const bool eigen_allowed = layer == "nn" || rel == fs::path("core") / "version.cpp";
    for (const std::string& v : Violations(layer, text.str(), eigen_allowed)) {
      violations.push_back(rel.string() + ": " + v);
    }
  }
  for (size_t i = 0; i < kLayers.size(); ++i) {
    INFO(kLayers[i]);
    CHECK(files[i] > 0);  // a layer of the table that no longer exists
  }
  std::string all;
  for (const std::string& v : violations) all += v + "\n";
  INFO(all);
  CHECK(violations.empty());
}
