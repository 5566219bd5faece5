// The entity / colour / action-phase tokens of a subgoal, which goal alignment ρ compares
// (paper: "simple rule-based parsing yields a paired entity and action-phase token").
// A token set is a bit mask over a fixed vocabulary, so ρ is two popcounts.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "mira/env/subgoal.h"

namespace mira::memory {

using TokenSet = uint32_t;

// The vocabulary, in bit order: entities (key door goal ball box lava hole), colours (red green
// blue purple yellow grey), phases (navigate pickup drop toggle reach avoid).
const std::vector<std::string>& TokenVocabulary();
// The bit of `token`, or nullopt when it is not in the vocabulary.
std::optional<TokenSet> TokenBit(const std::string& token);
// The tokens of a set, in vocabulary order.
std::vector<std::string> TokenNames(TokenSet set);

// Parses a subgoal description by rules: the first entity word (synonyms: "exit"/"target"
// square for goal, "water" for hole), colours named next to it, and the phase from its verb:
//   pick up / pickup / grab / take / collect / get the key  -> pickup
//   drop / put down / release                               -> drop
//   open / toggle / unlock                                  -> toggle
//   reach / get to / arrive / finish, or "go to the goal"   -> reach
//   avoid / stay away / don't step                          -> avoid
//   go to / move to / walk / head (to an object)           -> navigate
//   navigate / approach / face                              -> navigate (also for the goal)
// A text naming no phase gets "navigate" for objects and "reach" for the goal.
TokenSet ParseSubgoalTokens(const std::string& text);
// The tokens of an env subgoal (the same set ParseSubgoalTokens gives for SubgoalText(s)).
TokenSet SubgoalTokenSet(const env::Subgoal& s);

// The colour tokens' bits (to leave colours out of ρ, as the paper's entity-phase pairs do).
TokenSet ColourTokenMask();

// ρ: the Jaccard similarity |a ∩ b| / |a ∪ b| (0 when both are empty).
double Jaccard(TokenSet a, TokenSet b);

}  // namespace mira::memory
