// Segments against their level: the estimated subgoal reward r̂, and checking (and splitting) a
// segment from a file or an LLM by replaying it.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "mira/env/env.h"
#include "mira/memory/graph.h"

namespace mira::memory {

// r̂ of a segment of `length` actions that starts `d_start` actions from completing its subgoal
// and ends `d_end` actions from it (0 when it completes it), from the env's shortest paths:
//   r̂ = progress · efficiency,  progress = clamp(1 − d_end / d_start, 0, 1),
//                                efficiency = min(1, d_start / length)
// so a segment that completes its subgoal along a shortest path scores 1, a detour of twice the
// length 0.5, and one that gets only half-way along a shortest path 0.5. A segment that starts
// where its subgoal cannot be reached (d_start < 0) or is already done (d_start = 0) scores 0.
double SegmentReward(int d_start, int d_end, int length);

// One subgoal phase of a replayed segment.
struct PhasePiece {
  env::Subgoal subgoal;     // the env's plan subgoal during the piece
  std::vector<Step> steps;  // states as the replay produced them
  double r_hat = 0.0;       // SegmentReward over the piece
  bool completed = false;   // the piece ends with its subgoal done
};

// Replays segment `s` (which must have a level) on `params`' env from its first state, checking
// that every stated cell and direction is where its actions lead, and cuts it at subgoal-phase
// boundaries. Throws core::RuntimeError prefixed with `where` ("prior.json: segment 3, step 4:
// the actions lead to (2, 3) facing 1, the step says (2, 4) facing 1").
std::vector<PhasePiece> ReplaySegment(const Segment& s, const env::EnvParams& params,
                                      const std::string& where);

// Checks every segment of `graph` against `params` (actions the env has; for level segments,
// the replay above) and makes the graph ready for training: a segment spanning several subgoal
// phases becomes one segment per phase (the last keeps its ζ, earlier ones serve the env's
// subgoal of their phase, as subgoal nodes found or made by text), and every r̂ the file left
// out is estimated. Segments of any level keep their r̂ (which the file must then give).
// Target-frame segments and segments of any level are kept as they are (they need their r̂).
void PrepareGraph(Graph& graph, const env::EnvParams& params, const std::string& name);

// Re-expresses a one-phase level-frame segment in the frame of `subgoal` (the phase it serves,
// as the env's plan assigns it at the segment's first state): every cell becomes its offset
// from the subgoal's target and the segment applies on any level where that plan stage exists.
// Returns false (and changes nothing) when the subgoal has no target cell (a drop); true for a
// segment already in the target frame.
bool AnchorSegment(Segment& s, const env::Subgoal& subgoal);
// AnchorSegment for every level-frame segment of a prepared graph (PrepareGraph), the subgoal
// read from the segment's first state on its level. Returns how many were re-expressed.
int AnchorToTargets(Graph& graph, const env::EnvParams& params);

// One completed subgoal phase of the agent's, as the Evolving-Memory-Graph algorithm offers it
// to the graph after a batch.
struct AgentPhase {
  uint64_t level = 0;
  env::Subgoal subgoal;     // the phase's subgoal (the env's plan at its first state)
  bool final_goal = false;  // the last phase of a successful episode: it serves the final goal
  int distance = 0;         // shortest path from its first state to completing its subgoal
  std::vector<Step> steps;
  // The segments the phase met, with the share of each it followed (shaping's Follow).
  std::vector<std::pair<uint64_t, double>> followed;
};

struct AgentSegmentOptions {
  double min_r_hat = 0.5;          // memory.agent_min_r_hat: phases scoring less are not offered
  double validate_fraction = 0.5;  // memory.validate_fraction: following this much of the best
                                   // segment of its subgoal re-validates it
  Frame frame = Frame::kTarget;    // memory.frame: target-frame segments are anchored first
  MaintenanceOptions maintenance;
};

// Offers `phase` as an agent segment (confidence 1, r̂ = SegmentReward over the phase) serving
// `final_goal` (a goal id) or the subgoal node of its subgoal's text; re-validates the best
// segment of that subgoal when the phase followed it closely enough. Returns false when the
// phase's r̂ is below the options' minimum (nothing offered).
bool OfferAgentPhase(Graph& graph, AgentPhase phase, const std::string& final_goal,
                     const AgentSegmentOptions& options);

}  // namespace mira::memory
