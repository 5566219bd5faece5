// MiniGrid's agent-view RGB picture (RGBImgPartialObsWrapper, 8 px tiles), pixel-exact.
#pragma once

#include <cstdint>

namespace mira::env {

// Draws the 56x56x3 agent view (rgb[row][col][c], kRgbObsSize bytes) from a symbolic
// observation (image[vx][vy][c], kSymbolicObsSize bytes). The symbolic observation holds all the
// picture needs: unseen cells are (0,0,0), and the agent cell (3,6) holds the carried object's
// encoding (or empty). Allocates nothing; tiles are pre-rendered once per process.
void RenderAgentView(const uint8_t* symbolic, uint8_t* rgb);

// One 8x8x3 tile (row-major [py][px][c]) for a cell encoding (type, colour, state), as MiniGrid
// draws it; `agent_dir` is -1 for no agent, else 0..3; `highlight` as in the agent view.
// `type` 0 (unseen) or 1 (empty) draws an empty cell. Returns false for an encoding MiniGrid
// cannot draw.
bool RenderTile(int type, int colour, int state, int agent_dir, bool highlight, uint8_t* tile8);

// The same tile before the 3x3 averaging (24x24x3), for tests against the reference's stages.
bool RenderTileSupersampled(int type, int colour, int state, int agent_dir, bool highlight,
                            uint8_t* tile24);

}  // namespace mira::env
