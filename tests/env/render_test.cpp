#include "mira/env/render.h"

#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "mira/core/base64.h"
#include "mira/core/check.h"
#include "mira/env/env.h"

namespace {

using mira::core::DecodeBase64;
using mira::env::kRgbObsSize;
using mira::env::kSymbolicObsSize;
using mira::env::kViewSize;
using mira::env::RenderAgentView;
using mira::env::RenderTile;
using mira::env::RenderTileSupersampled;

constexpr int kTileBytes = 8 * 8 * 3;
constexpr int kSuperBytes = 24 * 24 * 3;

std::string GoldenDir() { return std::string(MIRA_GOLDEN_DIR); }

// The golden MiniGrid/BabyAI episode files; each carries rgb frames, so each must be present.
constexpr std::array<const char*, 7> kRgbEpisodeFiles = {
    "MiniGrid-DoorKey-5x5-v0.jsonl",
    "MiniGrid-DoorKey-8x8-v0.jsonl",
    "MiniGrid-LavaCrossingS9N1-v0.jsonl",
    "MiniGrid-RedBlueDoors-6x6-v0.jsonl",
    "BabyAI-GoToRedBall-v0.jsonl",
    "BabyAI-GoToRedBallNoDists-v0.jsonl",
    "DoorKey-8x8-inserted-distractors.jsonl",
};

// Index of the first differing byte, or -1; a readable location beats a 9408-byte dump.
int FirstDifference(const uint8_t* a, const uint8_t* b, int size) {
  const auto mismatch = std::mismatch(a, a + size, b);
  return mismatch.first == a + size ? -1 : static_cast<int>(mismatch.first - a);
}

std::string DescribePixel(int index, int side) {
  std::ostringstream out;
  out << "row " << index / 3 / side << " col " << index / 3 % side << " channel " << index % 3;
  return out.str();
}

// image[vx][vy][c] as nested JSON lists -> the flat symbolic layout RenderAgentView reads.
std::array<uint8_t, kSymbolicObsSize> SymbolicFromJson(const nlohmann::json& image) {
  REQUIRE(image.size() == static_cast<size_t>(kViewSize));
  std::array<uint8_t, kSymbolicObsSize> symbolic{};
  for (int vx = 0; vx < kViewSize; ++vx) {
    REQUIRE(image[vx].size() == static_cast<size_t>(kViewSize));
    for (int vy = 0; vy < kViewSize; ++vy) {
      for (int c = 0; c < 3; ++c) {
        symbolic[(vx * kViewSize + vy) * 3 + c] = image[vx][vy][c].get<uint8_t>();
      }
    }
  }
  return symbolic;
}

// Renders `obs["image"]` and compares it with `obs["rgb"]`; returns 1 if a frame was checked.
int CheckFrame(const nlohmann::json& obs, const std::string& where) {
  if (!obs.contains("rgb")) return 0;
  INFO(where);
  const std::vector<uint8_t> expected = DecodeBase64(obs["rgb"].get<std::string>());
  REQUIRE(expected.size() == static_cast<size_t>(kRgbObsSize));
  const auto symbolic = SymbolicFromJson(obs["image"]);
  std::array<uint8_t, kRgbObsSize> rgb{};
  RenderAgentView(symbolic.data(), rgb.data());
  const int diff = FirstDifference(rgb.data(), expected.data(), kRgbObsSize);
  INFO("first difference: " << (diff < 0 ? "none" : DescribePixel(diff, 56)));
  CHECK(diff == -1);
  return 1;
}

std::array<uint8_t, kTileBytes> Tile(int type, int colour, int state, int agent_dir,
                                     bool highlight) {
  std::array<uint8_t, kTileBytes> tile{};
  REQUIRE(RenderTile(type, colour, state, agent_dir, highlight, tile.data()));
  return tile;
}

// Copies view cell (vx, vy) out of a 56x56 frame.
std::array<uint8_t, kTileBytes> CellOf(const std::array<uint8_t, kRgbObsSize>& rgb, int vx,
                                       int vy) {
  std::array<uint8_t, kTileBytes> tile{};
  for (int py = 0; py < 8; ++py) {
    std::copy_n(rgb.begin() + ((vy * 8 + py) * 56 + vx * 8) * 3, 24, tile.begin() + py * 24);
  }
  return tile;
}

TEST_CASE("RenderTile matches every golden 8px tile and its 24x24 supersampled picture",
          "[render]") {
  const std::string path = GoldenDir() + "/tiles-8px.json";
  std::ifstream file(path);
  INFO(path);
  REQUIRE(file.is_open());
  const nlohmann::json golden = nlohmann::json::parse(file);
  REQUIRE(golden.at("tile_size") == 8);
  REQUIRE(golden.at("subdivs") == 3);

  int checked = 0;
  for (const nlohmann::json& entry : golden.at("tiles")) {
    int type = 1, colour = 0, state = 0;  // null encoding = empty cell
    if (!entry.at("encoding").is_null()) {
      type = entry["encoding"][0];
      colour = entry["encoding"][1];
      state = entry["encoding"][2];
    }
    const int agent_dir = entry.at("agent_dir").is_null() ? -1 : entry["agent_dir"].get<int>();
    const bool highlight = entry.at("highlight");
    INFO("encoding " << entry["encoding"].dump() << " agent_dir " << agent_dir << " highlight "
                     << highlight);

    const std::vector<uint8_t> want24 = DecodeBase64(entry.at("super24").get<std::string>());
    const std::vector<uint8_t> want8 = DecodeBase64(entry.at("tile8").get<std::string>());
    REQUIRE(want24.size() == static_cast<size_t>(kSuperBytes));
    REQUIRE(want8.size() == static_cast<size_t>(kTileBytes));

    std::array<uint8_t, kSuperBytes> got24{};
    std::array<uint8_t, kTileBytes> got8{};
    REQUIRE(RenderTileSupersampled(type, colour, state, agent_dir, highlight, got24.data()));
    REQUIRE(RenderTile(type, colour, state, agent_dir, highlight, got8.data()));
    const int diff24 = FirstDifference(got24.data(), want24.data(), kSuperBytes);
    const int diff8 = FirstDifference(got8.data(), want8.data(), kTileBytes);
    INFO("super24 first difference: " << (diff24 < 0 ? "none" : DescribePixel(diff24, 24)));
    INFO("tile8 first difference: " << (diff8 < 0 ? "none" : DescribePixel(diff8, 8)));
    CHECK(diff24 == -1);
    CHECK(diff8 == -1);
    ++checked;
  }
  // 51 encodings x (no agent + 4 directions) x highlight on/off: a short file would hide gaps.
  CHECK(checked == 510);
}

TEST_CASE("RenderTile reproduces the spec's check values for the empty tile", "[render]") {
  const auto plain = Tile(1, 0, 0, -1, false);
  const auto lit = Tile(1, 0, 0, -1, true);
  auto red = [](const std::array<uint8_t, kTileBytes>& tile, int px, int py) {
    return static_cast<int>(tile[(py * 8 + px) * 3]);
  };
  CHECK(red(plain, 0, 0) == 55);
  CHECK(red(plain, 5, 0) == 33);
  CHECK(red(plain, 0, 5) == 33);
  CHECK(red(plain, 4, 4) == 0);
  CHECK(red(lit, 0, 0) == 114);
  CHECK(red(lit, 5, 0) == 99);
  CHECK(red(lit, 0, 5) == 99);
  CHECK(red(lit, 4, 4) == 76);
  // Unseen draws the same empty cell.
  CHECK(Tile(0, 0, 0, -1, false) == plain);
}

TEST_CASE("RenderTile refuses encodings MiniGrid never produces", "[render]") {
  std::array<uint8_t, kSuperBytes> buffer{};
  CHECK_FALSE(RenderTile(10, 0, 0, -1, false, buffer.data()));  // agent code
  CHECK_FALSE(RenderTile(-1, 0, 0, -1, false, buffer.data()));
  CHECK_FALSE(RenderTile(6, 6, 0, -1, false, buffer.data()));  // no seventh colour
  CHECK_FALSE(RenderTile(4, 0, 3, -1, false, buffer.data()));  // no fourth door state
  CHECK_FALSE(RenderTile(5, 0, 1, -1, false, buffer.data()));  // only doors have a state
  CHECK_FALSE(RenderTile(8, 0, 0, -1, false, buffer.data()));  // goal is always green
  CHECK_FALSE(RenderTile(9, 1, 0, -1, false, buffer.data()));  // lava is always red
  CHECK_FALSE(RenderTile(1, 2, 0, -1, false, buffer.data()));  // empty has no colour
  CHECK_FALSE(RenderTile(6, 0, 0, 4, false, buffer.data()));   // directions are 0..3
  CHECK_FALSE(RenderTileSupersampled(6, 0, 0, -2, false, buffer.data()));
  CHECK(RenderTile(8, 1, 0, -1, false, buffer.data()));
  CHECK(RenderTile(9, 0, 0, 3, true, buffer.data()));
}

TEST_CASE("RenderAgentView lays out plain unseen tiles, highlighted seen tiles and the agent",
          "[render]") {
  std::array<uint8_t, kSymbolicObsSize> symbolic{};  // all unseen
  auto set = [&symbolic](int vx, int vy, uint8_t type, uint8_t colour, uint8_t state) {
    uint8_t* cell = symbolic.data() + (vx * kViewSize + vy) * 3;
    cell[0] = type;
    cell[1] = colour;
    cell[2] = state;
  };
  set(3, 6, 5, 4, 0);  // carrying a yellow key
  set(2, 6, 1, 0, 0);  // empty, seen
  set(0, 0, 2, 5, 0);  // grey wall, far left
  set(6, 1, 4, 3, 2);  // locked purple door (vx = 6 distinguishes column-first layout)
  std::array<uint8_t, kRgbObsSize> rgb{};
  RenderAgentView(symbolic.data(), rgb.data());

  CHECK(CellOf(rgb, 3, 6) == Tile(5, 4, 0, 3, true));
  CHECK(CellOf(rgb, 2, 6) == Tile(1, 0, 0, -1, true));
  CHECK(CellOf(rgb, 0, 0) == Tile(2, 5, 0, -1, true));
  CHECK(CellOf(rgb, 6, 1) == Tile(4, 3, 2, -1, true));
  CHECK(CellOf(rgb, 1, 6) == Tile(1, 0, 0, -1, false));
  CHECK(CellOf(rgb, 1, 6) == CellOf(rgb, 6, 0));
}

TEST_CASE("RenderAgentView rejects an encoding MiniGrid never makes", "[render]") {
  std::array<uint8_t, kSymbolicObsSize> symbolic{};
  std::array<uint8_t, kRgbObsSize> rgb{};
  symbolic[(3 * kViewSize + 6) * 3] = 1;
  symbolic[0] = 8;  // a red goal
  CHECK_THROWS_AS(RenderAgentView(symbolic.data(), rgb.data()), mira::core::InternalError);
  symbolic[0] = 200;  // out of range
  CHECK_THROWS_AS(RenderAgentView(symbolic.data(), rgb.data()), mira::core::InternalError);
}

TEST_CASE("RenderAgentView matches every golden rgb frame of the MiniGrid episodes", "[render]") {
  namespace fs = std::filesystem;
  const fs::path dir = GoldenDir();
  // Missing files fail rather than shrink the test; extra .jsonl files are checked as well.
  const std::set<std::string> required(kRgbEpisodeFiles.begin(), kRgbEpisodeFiles.end());
  std::set<std::string> names = required;
  for (const char* name : kRgbEpisodeFiles) {
    INFO("missing golden file " << (dir / name).string());
    REQUIRE(fs::is_regular_file(dir / name));
  }
  for (const fs::directory_entry& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() == ".jsonl") names.insert(entry.path().filename().string());
  }

  int total_frames = 0;
  for (const std::string& name : names) {
    std::ifstream file(dir / name);
    INFO((dir / name).string());
    REQUIRE(file.is_open());
    int frames = 0;
    std::string line;
    while (std::getline(file, line)) {
      if (line.empty()) continue;
      const nlohmann::json episode = nlohmann::json::parse(line);
      const std::string id = episode.value("episode_id", std::string("?"));
      if (episode.contains("initial_obs")) {
        frames += CheckFrame(episode["initial_obs"], id + " initial_obs");
      }
      for (const nlohmann::json& step : episode.value("steps", nlohmann::json::array())) {
        frames += CheckFrame(step, id + " step " + std::to_string(step.value("t", 0)));
      }
    }
    if (required.contains(name)) CHECK(frames > 0);
    total_frames += frames;
  }
  CHECK(total_frames > 0);
}

}  // namespace
