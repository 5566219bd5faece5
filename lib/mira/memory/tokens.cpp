#include "mira/memory/tokens.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>

namespace mira::memory {
namespace {

constexpr std::array<const char*, 19> kVocabulary = {
    "key",    "door",   "goal", "ball",     "box",    "lava", "hole",   "red",   "green", "blue",
    "purple", "yellow", "grey", "navigate", "pickup", "drop", "toggle", "reach", "avoid"};
constexpr int kFirstColour = 7;
constexpr int kFirstPhase = 13;

TokenSet Bit(const char* name) { return *TokenBit(name); }

std::vector<std::string> Words(const std::string& text) {
  std::vector<std::string> words;
  std::string w;
  for (char c : text) {
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '\'') {
      w += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    } else if (!w.empty()) {
      words.push_back(std::move(w));
      w.clear();
    }
  }
  if (!w.empty()) words.push_back(std::move(w));
  return words;
}

// The entity a word names (plural forms too), or "".
std::string EntityWord(const std::string& w, const std::string& next) {
  static const std::array<std::pair<const char*, const char*>, 14> kWords = {{
      {"key", "key"},
      {"keys", "key"},
      {"door", "door"},
      {"doors", "door"},
      {"goal", "goal"},
      {"exit", "goal"},
      {"ball", "ball"},
      {"balls", "ball"},
      {"box", "box"},
      {"boxes", "box"},
      {"lava", "lava"},
      {"hole", "hole"},
      {"holes", "hole"},
      {"water", "hole"},
  }};
  for (const auto& [word, entity] : kWords) {
    if (w == word) return entity;
  }
  if (w == "target" && (next == "square" || next == "cell")) return "goal";
  return "";
}

std::string ColourWord(const std::string& w) {
  if (w == "gray") return "grey";
  for (int i = kFirstColour; i < kFirstPhase; ++i) {
    if (w == kVocabulary[i]) return w;
  }
  return "";
}

}  // namespace

TokenSet ColourTokenMask() {
  TokenSet mask = 0;
  for (int i = kFirstColour; i < kFirstPhase; ++i) mask |= TokenSet{1} << i;
  return mask;
}

const std::vector<std::string>& TokenVocabulary() {
  static const std::vector<std::string> v(kVocabulary.begin(), kVocabulary.end());
  return v;
}

std::optional<TokenSet> TokenBit(const std::string& token) {
  for (size_t i = 0; i < kVocabulary.size(); ++i) {
    if (token == kVocabulary[i]) return TokenSet{1} << i;
  }
  return std::nullopt;
}

std::vector<std::string> TokenNames(TokenSet set) {
  std::vector<std::string> names;
  for (size_t i = 0; i < kVocabulary.size(); ++i) {
    if (set & (TokenSet{1} << i)) names.emplace_back(kVocabulary[i]);
  }
  return names;
}

TokenSet ParseSubgoalTokens(const std::string& text) {
  const std::vector<std::string> w = Words(text);
  const auto at = [&](size_t i) { return i < w.size() ? w[i] : std::string(); };
  // The entity: the first entity word, and a colour right before it.
  std::string entity, colour;
  for (size_t i = 0; i < w.size() && entity.empty(); ++i) {
    entity = EntityWord(w[i], at(i + 1));
    if (!entity.empty() && i > 0) colour = ColourWord(w[i - 1]);
  }
  // The phase: the first verb phrase that names one.
  std::string phase;
  for (size_t i = 0; i < w.size() && phase.empty(); ++i) {
    const std::string& a = w[i];
    const std::string b = at(i + 1);
    const auto key_within = [&](size_t from) {  // "get the (yellow) key"
      for (size_t k = from; k < from + 3 && k < w.size(); ++k) {
        if (EntityWord(w[k], "") == "key") return true;
      }
      return false;
    };
    if (a == "pick" || a == "pickup" || a == "grab" || a == "take" || a == "collect" ||
        (a == "get" && b != "to" && key_within(i + 1))) {
      phase = "pickup";
    } else if (a == "drop" || (a == "put" && b == "down") || a == "release") {
      phase = "drop";
    } else if (a == "open" || a == "opens" || a == "toggle" || a == "unlock") {
      phase = "toggle";
    } else if (a == "reach" || (a == "get" && b == "to") || a == "arrive" || a == "finish") {
      phase = "reach";
    } else if (a == "avoid" || (a == "stay" && b == "away") || a == "don't" || a == "dont") {
      phase = "avoid";
    } else if (a == "go" || a == "move" || a == "walk" || a == "head") {
      phase = entity == "goal" ? "reach" : "navigate";  // "go to the goal" means reach it
    } else if (a == "navigate" || a == "approach" || a == "face") {
      phase = "navigate";
    }
  }
  if (phase.empty()) phase = entity == "goal" ? "reach" : "navigate";
  TokenSet set = Bit(phase.c_str());
  if (!entity.empty()) set |= Bit(entity.c_str());
  if (!colour.empty()) set |= Bit(colour.c_str());
  return set;
}

TokenSet SubgoalTokenSet(const env::Subgoal& s) {
  TokenSet set = 0;
  for (const std::string& t : env::SubgoalTokens(s)) {
    if (auto bit = TokenBit(t)) set |= *bit;  // "none" (no entity) has no token
  }
  return set;
}

double Jaccard(TokenSet a, TokenSet b) {
  const int uni = std::popcount(a | b);
  if (uni == 0) return 0.0;
  return static_cast<double>(std::popcount(a & b)) / uni;
}

}  // namespace mira::memory
