#include "mira/env/render.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <numbers>

#include "mira/core/check.h"
#include "mira/env/env.h"

namespace mira::env {
namespace {

// Type, colour and state codes (spec section 2).
constexpr int kTypeUnseen = 0;
constexpr int kTypeEmpty = 1;
constexpr int kTypeWall = 2;
constexpr int kTypeFloor = 3;
constexpr int kTypeDoor = 4;
constexpr int kTypeKey = 5;
constexpr int kTypeBall = 6;
constexpr int kTypeBox = 7;
constexpr int kTypeGoal = 8;
constexpr int kTypeLava = 9;
constexpr int kTypeCount = 10;  // the agent code (10) never reaches a tile
constexpr int kColourCount = 6;
constexpr int kStateCount = 3;
constexpr int kColourRed = 0;
constexpr int kColourGreen = 1;
constexpr int kStateOpen = 0;
constexpr int kStateClosed = 1;
constexpr int kStateLocked = 2;

constexpr int kSubdivs = 3;                         // MiniGrid's supersampling factor
constexpr int kSuperSide = kTilePixels * kSubdivs;  // 24
constexpr int kSuperBytes = kSuperSide * kSuperSide * 3;
constexpr int kTileRowBytes = kTilePixels * 3;
constexpr int kTileBytes = kTilePixels * kTileRowBytes;
constexpr int kRgbRowBytes = kRgbSide * 3;
constexpr int kAgentViewDir = 3;  // the agent view always draws the agent pointing up

// Colours are doubles because MiniGrid computes some (C/2, 0.45*C) in float64 and truncates
// them when writing into its uint8 image.
struct Colour {
  double r, g, b;
};

constexpr std::array<Colour, kColourCount> kPalette = {{
    {255, 0, 0},      // red
    {0, 255, 0},      // green
    {0, 0, 255},      // blue
    {112, 39, 195},   // purple
    {255, 255, 0},    // yellow
    {100, 100, 100},  // grey
}};
constexpr Colour kBlack = {0, 0, 0};
constexpr Colour kGridLine = {100, 100, 100};
constexpr Colour kLavaOrange = {255, 128, 0};
constexpr Colour kAgentRed = {255, 0, 0};

Colour Scale(const Colour& c, double factor) { return {c.r * factor, c.g * factor, c.b * factor}; }

// The 24x24 picture one tile is drawn into; sub-pixels are tested at their centres.
class SuperTile {
 public:
  explicit SuperTile(uint8_t* pixels) : pixels_(pixels) { std::memset(pixels_, 0, kSuperBytes); }

  // Overwrites every sub-pixel whose centre satisfies `inside(x, y)` (unit square, y down).
  template <typename Inside>
  void Fill(const Inside& inside, const Colour& colour) {
    const uint8_t rgb[3] = {static_cast<uint8_t>(colour.r), static_cast<uint8_t>(colour.g),
                            static_cast<uint8_t>(colour.b)};
    for (int sy = 0; sy < kSuperSide; ++sy) {
      for (int sx = 0; sx < kSuperSide; ++sx) {
        const double x = (sx + 0.5) / kSuperSide;
        const double y = (sy + 0.5) / kSuperSide;
        if (inside(x, y)) std::memcpy(pixels_ + (sy * kSuperSide + sx) * 3, rgb, 3);
      }
    }
  }

  void Rect(double x0, double x1, double y0, double y1, const Colour& colour) {
    Fill([=](double x, double y) { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }, colour);
  }

  void Disc(double cx, double cy, double r, const Colour& colour) {
    Fill([=](double x, double y) { return (x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r; },
         colour);
  }

  // Thick segment, tested the way MiniGrid does: bounding-box escape, then the distance to the
  // projection onto the unit direction, clamped to the segment.
  void Capsule(double x0, double y0, double x1, double y1, double r, const Colour& colour) {
    const double length = std::sqrt((x1 - x0) * (x1 - x0) + (y1 - y0) * (y1 - y0));
    const double ux = (x1 - x0) / length;
    const double uy = (y1 - y0) / length;
    const double x_min = std::min(x0, x1) - r;
    const double x_max = std::max(x0, x1) + r;
    const double y_min = std::min(y0, y1) - r;
    const double y_max = std::max(y0, y1) + r;
    Fill(
        [=](double x, double y) {
          if (x < x_min || x > x_max || y < y_min || y > y_max) return false;
          const double a = std::clamp((x - x0) * ux + (y - y0) * uy, 0.0, length);
          const double dx = x - (x0 + a * ux);
          const double dy = y - (y0 + a * uy);
          return std::sqrt(dx * dx + dy * dy) <= r;
        },
        colour);
  }

  // The agent triangle pointing towards +x, turned by dir * 90 degrees. MiniGrid rotates the
  // test point rather than the triangle, so cos(-3pi/2) stays the tiny non-zero double.
  void AgentTriangle(int dir, const Colour& colour) {
    const double ax = 0.12, ay = 0.19, bx = 0.87, by = 0.50, cx = 0.12, cy = 0.81;
    const double v0x = cx - ax, v0y = cy - ay, v1x = bx - ax, v1y = by - ay;
    const double dot00 = v0x * v0x + v0y * v0y;
    const double dot01 = v0x * v1x + v0y * v1y;
    const double dot11 = v1x * v1x + v1y * v1y;
    const double inv_denom = 1 / (dot00 * dot11 - dot01 * dot01);
    const double theta = 0.5 * std::numbers::pi * dir;
    const double cos_t = std::cos(-theta);
    const double sin_t = std::sin(-theta);
    Fill(
        [=](double x, double y) {
          const double rx = x - 0.5, ry = y - 0.5;
          const double px = 0.5 + rx * cos_t - ry * sin_t;
          const double py = 0.5 + ry * cos_t + rx * sin_t;
          const double v2x = px - ax, v2y = py - ay;
          const double dot02 = v0x * v2x + v0y * v2y;
          const double dot12 = v1x * v2x + v1y * v2y;
          const double u = (dot11 * dot02 - dot01 * dot12) * inv_denom;
          const double v = (dot00 * dot12 - dot01 * dot02) * inv_denom;
          return u >= 0 && v >= 0 && u + v < 1;  // strict on the third edge, as MiniGrid
        },
        colour);
  }

  // Blends towards white by 0.3, truncating like MiniGrid's float -> uint8 store.
  void Highlight() {
    for (int i = 0; i < kSuperBytes; ++i) {
      const double v = pixels_[i];
      pixels_[i] = static_cast<uint8_t>(v + 0.3 * (255 - v));
    }
  }

 private:
  uint8_t* pixels_;
};

// True for exactly the encodings MiniGrid's encoder produces (spec section 2): doors use the
// state, goal is always green, lava always red, everything else has state 0.
constexpr bool IsDrawable(int type, int colour, int state) {
  if (type < 0 || type >= kTypeCount || colour < 0 || colour >= kColourCount || state < 0 ||
      state >= kStateCount) {
    return false;
  }
  switch (type) {
    case kTypeUnseen:
    case kTypeEmpty: return colour == 0 && state == 0;
    case kTypeDoor: return true;
    case kTypeGoal: return colour == kColourGreen && state == 0;
    case kTypeLava: return colour == kColourRed && state == 0;
    default: return state == 0;
  }
}

void DrawObject(int type, int colour, int state, SuperTile& tile) {
  const Colour& c = kPalette[colour];
  switch (type) {
    case kTypeWall:
    case kTypeGoal: tile.Rect(0, 1, 0, 1, c); break;
    case kTypeFloor: tile.Rect(0.031, 1, 0.031, 1, Scale(c, 0.5)); break;
    case kTypeLava:
      tile.Rect(0, 1, 0, 1, kLavaOrange);
      for (int i = 0; i < 3; ++i) {
        const double lo = 0.3 + 0.2 * i;
        const double hi = 0.4 + 0.2 * i;
        tile.Capsule(0.1, lo, 0.3, hi, 0.03, kBlack);
        tile.Capsule(0.3, hi, 0.5, lo, 0.03, kBlack);
        tile.Capsule(0.5, lo, 0.7, hi, 0.03, kBlack);
        tile.Capsule(0.7, hi, 0.9, lo, 0.03, kBlack);
      }
      break;
    case kTypeDoor:
      if (state == kStateOpen) {
        tile.Rect(0.88, 1, 0, 1, c);
        tile.Rect(0.92, 0.96, 0.04, 0.96, kBlack);
      } else if (state == kStateLocked) {
        tile.Rect(0, 1, 0, 1, c);
        tile.Rect(0.06, 0.94, 0.06, 0.94, Scale(c, 0.45));
        tile.Rect(0.52, 0.75, 0.50, 0.56, c);  // key slot
      } else {
        static_assert(kStateClosed == 1);
        tile.Rect(0, 1, 0, 1, c);
        tile.Rect(0.04, 0.96, 0.04, 0.96, kBlack);
        tile.Rect(0.08, 0.92, 0.08, 0.92, c);
        tile.Rect(0.12, 0.88, 0.12, 0.88, kBlack);
        tile.Disc(0.75, 0.50, 0.08, c);  // handle
      }
      break;
    case kTypeKey:
      tile.Rect(0.50, 0.63, 0.31, 0.88, c);  // shaft
      tile.Rect(0.38, 0.50, 0.59, 0.66, c);  // teeth
      tile.Rect(0.38, 0.50, 0.81, 0.88, c);
      tile.Disc(0.56, 0.28, 0.190, c);  // ring
      tile.Disc(0.56, 0.28, 0.064, kBlack);
      break;
    case kTypeBall: tile.Disc(0.5, 0.5, 0.31, c); break;
    case kTypeBox:
      tile.Rect(0.12, 0.88, 0.12, 0.88, c);
      tile.Rect(0.18, 0.82, 0.18, 0.82, kBlack);
      tile.Rect(0.16, 0.84, 0.47, 0.53, c);
      break;
    default:  // unseen and empty draw nothing beyond the grid lines
      break;
  }
}

// Integer 3x3 mean with floor: equal to MiniGrid's two float64 means truncated to uint8.
void Downsample(const uint8_t* super24, uint8_t* tile8) {
  for (int py = 0; py < kTilePixels; ++py) {
    for (int px = 0; px < kTilePixels; ++px) {
      for (int ch = 0; ch < 3; ++ch) {
        int sum = 0;
        for (int dy = 0; dy < kSubdivs; ++dy) {
          for (int dx = 0; dx < kSubdivs; ++dx) {
            sum += super24[((py * kSubdivs + dy) * kSuperSide + px * kSubdivs + dx) * 3 + ch];
          }
        }
        tile8[(py * kTilePixels + px) * 3 + ch] = static_cast<uint8_t>(sum / 9);
      }
    }
  }
}

constexpr int kNumKeys = kTypeCount * kColourCount * kStateCount;

constexpr int CountDrawable() {
  int count = 0;
  for (int type = 0; type < kTypeCount; ++type) {
    for (int colour = 0; colour < kColourCount; ++colour) {
      for (int state = 0; state < kStateCount; ++state) count += IsDrawable(type, colour, state);
    }
  }
  return count;
}
constexpr int kNumDrawable = CountDrawable();  // 52 encodings, unseen included
static_assert(2 * kNumDrawable < 255, "tile slots must fit in uint8_t with kNoSlot spare");
constexpr uint8_t kNoSlot = 0xFF;

constexpr int EncodingKey(int type, int colour, int state) {
  return (type * kColourCount + colour) * kStateCount + state;
}

// Every 8 px tile the agent view can show, built once. The slot tables map an encoding key to
// its tile: `cell` for ordinary cells (highlighted if seen, plain empty if unseen), `agent` for
// the agent's cell (the same with the agent triangle on top).
struct TileTable {
  static constexpr int kMaxTiles = 2 * kNumDrawable;
  std::array<uint8_t, kNumKeys> cell_slot;
  std::array<uint8_t, kNumKeys> agent_slot;
  std::array<std::array<uint8_t, kTileBytes>, kMaxTiles> tiles;
  int num_tiles = 0;
};

TileTable BuildTileTable() {
  TileTable table;
  table.cell_slot.fill(kNoSlot);
  table.agent_slot.fill(kNoSlot);
  auto add_tile = [&table](int type, int colour, int state, int agent_dir) {
    // What MiniGrid's agent view does with a cell: an unseen cell has been cleared to empty
    // and is not highlighted; everything seen is highlighted.
    const bool seen = type != kTypeUnseen;
    const bool ok =
        RenderTile(type, colour, state, agent_dir, seen, table.tiles[table.num_tiles].data());
    MIRA_CHECK(ok, "encoding passed IsDrawable but cannot be drawn");
    return static_cast<uint8_t>(table.num_tiles++);
  };
  for (int type = 0; type < kTypeCount; ++type) {
    for (int colour = 0; colour < kColourCount; ++colour) {
      for (int state = 0; state < kStateCount; ++state) {
        if (!IsDrawable(type, colour, state)) continue;
        const int key = EncodingKey(type, colour, state);
        table.cell_slot[key] = add_tile(type, colour, state, -1);
        table.agent_slot[key] = add_tile(type, colour, state, kAgentViewDir);
      }
    }
  }
  return table;
}

const TileTable& Tiles() {
  static const TileTable table = BuildTileTable();  // thread-safe lazy init (magic static)
  return table;
}

}  // namespace

bool RenderTileSupersampled(int type, int colour, int state, int agent_dir, bool highlight,
                            uint8_t* tile24) {
  if (!IsDrawable(type, colour, state) || agent_dir < -1 || agent_dir > 3) return false;
  SuperTile tile(tile24);
  tile.Rect(0, 0.031, 0, 1, kGridLine);
  tile.Rect(0, 1, 0, 0.031, kGridLine);
  DrawObject(type, colour, state, tile);
  if (agent_dir >= 0) tile.AgentTriangle(agent_dir, kAgentRed);
  if (highlight) tile.Highlight();
  return true;
}

bool RenderTile(int type, int colour, int state, int agent_dir, bool highlight, uint8_t* tile8) {
  std::array<uint8_t, kSuperBytes> super24;
  if (!RenderTileSupersampled(type, colour, state, agent_dir, highlight, super24.data())) {
    return false;
  }
  Downsample(super24.data(), tile8);
  return true;
}

void RenderAgentView(const uint8_t* symbolic, uint8_t* rgb) {
  const TileTable& table = Tiles();
  constexpr int agent_vx = kViewSize / 2;
  constexpr int agent_vy = kViewSize - 1;
  for (int vy = 0; vy < kViewSize; ++vy) {
    for (int vx = 0; vx < kViewSize; ++vx) {
      const uint8_t* cell = symbolic + (vx * kViewSize + vy) * 3;
      const bool in_range = cell[0] < kTypeCount && cell[1] < kColourCount && cell[2] < kStateCount;
      MIRA_CHECK(in_range, "symbolic observation holds an out-of-range encoding");
      const int key = EncodingKey(cell[0], cell[1], cell[2]);
      const bool is_agent = vx == agent_vx && vy == agent_vy;
      const uint8_t slot = is_agent ? table.agent_slot[key] : table.cell_slot[key];
      MIRA_CHECK(slot != kNoSlot, "symbolic observation holds an encoding MiniGrid never makes");
      const uint8_t* tile = table.tiles[slot].data();
      uint8_t* out = rgb + vy * kTilePixels * kRgbRowBytes + vx * kTileRowBytes;
      for (int py = 0; py < kTilePixels; ++py) {
        std::memcpy(out + py * kRgbRowBytes, tile + py * kTileRowBytes, kTileRowBytes);
      }
    }
  }
}

}  // namespace mira::env
