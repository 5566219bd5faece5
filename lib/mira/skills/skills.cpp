#include "mira/skills/skills.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <stdexcept>

#include "mira/env/subgoal.h"

namespace mira::skills {

using env::Cell;
using env::GridCore;
using env::MiniGridEnv;

namespace {

bool IsObject(uint8_t type) {
  return type == env::kDoor || type == env::kKey || type == env::kBall || type == env::kBox ||
         type == env::kGoal;
}

bool Matches(const Cell& c, uint8_t type, int colour) {
  return (type == 0 ? c.type == env::kKey || c.type == env::kBall || c.type == env::kBox
                    : c.type == type) &&
         (colour < 0 || c.colour == colour);
}

// Known cells of the level satisfying `pred`.
template <typename Pred>
std::vector<env::Pos> KnownCells(const GridCore& g, const WorldModel& world, Pred pred) {
  std::vector<env::Pos> out;
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      if (world.Seen(x, y) && pred(world.At(x, y), x, y)) out.push_back({x, y});
    }
  }
  return out;
}

env::Pos Ahead(const GridCore& g) {
  const env::Pos p = g.AgentPos();
  return {p.x + env::kDirVec[g.dir].x, p.y + env::kDirVec[g.dir].y};
}

// The first action of a shortest walk over the known cells to `targets` (face: until facing
// one; else standing on one). Done when already there.
SkillStep Walk(const GridCore& known, const std::vector<env::Pos>& targets, bool face,
               const std::string& what) {
  if (targets.empty()) return {SkillStatus::kFailed, -1, what + " is not known"};
  const env::DistanceField field(known, targets, face);
  const env::Pos p = known.AgentPos();
  const int d = field.At(p.x, p.y, known.dir);
  if (d == env::DistanceField::kUnreachable) {
    return {SkillStatus::kFailed, -1, "no known path leads to " + what};
  }
  if (d == 0) return {SkillStatus::kDone, -1, ""};
  const env::Pos f = Ahead(known);
  if (field.At(f.x, f.y, known.dir) == d - 1) return {SkillStatus::kRunning, env::kForward, ""};
  if (field.At(p.x, p.y, (known.dir + 3) & 3) == d - 1) {
    return {SkillStatus::kRunning, env::kLeft, ""};
  }
  return {SkillStatus::kRunning, env::kRight, ""};
}

std::string ObjectWords(uint8_t type, int colour) {
  std::string out = "the ";
  if (colour >= 0) out += std::string(env::ColourName(colour)) + " ";
  out += type == 0 ? "object" : env::TypeName(type);
  return out;
}

// "'<text>' <rest>", built by appending (GCC 12 warns about operator+ chains on temporaries).
std::string Quoted(std::string_view text, std::string_view rest) {
  std::string out;
  out.reserve(text.size() + rest.size() + 3);
  out.append("'").append(text).append("' ").append(rest);
  return out;
}

std::string Lower(std::string_view text) {
  std::string out;
  for (char ch : text) out += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return out;
}

// Where `word` first occurs in `text` as a whole word, or npos.
size_t FindWord(const std::string& text, std::string_view word) {
  size_t at = 0;
  while ((at = text.find(word, at)) != std::string::npos) {
    const bool left = at == 0 || !std::isalpha(static_cast<unsigned char>(text[at - 1]));
    const size_t end = at + word.size();
    const bool right = end >= text.size() || !std::isalpha(static_cast<unsigned char>(text[end]));
    if (left && right) return at;
    at = end;
  }
  return std::string::npos;
}

bool HasWord(const std::string& text, std::string_view word) {
  return FindWord(text, word) != std::string::npos;
}

}  // namespace

void WorldModel::Reset() {
  seen_.reset();
  std::fill(cells_.begin(), cells_.end(), env::kGreyWall);
  objects_ = 0;
}

void WorldModel::Set(int index, const Cell& cell) {
  const bool was = seen_[index] && IsObject(cells_[index].type);
  seen_[index] = true;
  cells_[index] = cell;
  objects_ += static_cast<int>(IsObject(cell.type)) - static_cast<int>(was);
}

void WorldModel::Observe(const MiniGridEnv& env, bool full) {
  const GridCore& g = env.Core();
  if (full) {
    for (int y = 0; y < g.height; ++y) {
      for (int x = 0; x < g.width; ++x) Set(GridCore::Index(x, y), g.At(x, y));
    }
    return;
  }
  std::array<uint8_t, env::kSymbolicObsSize> obs{};
  env.WriteSymbolicObs(obs.data());
  const env::Pos a = g.AgentPos();
  const env::Pos f = env::kDirVec[g.dir];
  const env::Pos r = env::kDirVec[(g.dir + 1) & 3];
  for (int vx = 0; vx < env::kViewSize; ++vx) {
    for (int vy = 0; vy < env::kViewSize; ++vy) {
      const uint8_t* c = &obs[static_cast<size_t>((vx * env::kViewSize + vy) * 3)];
      if (c[0] == env::kUnseen) continue;
      const int ahead = env::kViewSize - 1 - vy, right = vx - env::kViewSize / 2;
      const int x = a.x + f.x * ahead + r.x * right, y = a.y + f.y * ahead + r.y * right;
      if (!g.InGrid(x, y)) continue;
      // The agent's own cell shows what it carries; the cell under it is the grid's.
      Set(GridCore::Index(x, y), ahead == 0 && right == 0 ? g.At(x, y) : Cell{c[0], c[1], c[2], 0});
    }
  }
}

std::string WorldModel::Save() const {
  std::string out;
  out.reserve(cells_.size() * 5);
  for (size_t i = 0; i < cells_.size(); ++i) {
    out += static_cast<char>(seen_[i] ? 1 : 0);
    out += static_cast<char>(cells_[i].type);
    out += static_cast<char>(cells_[i].colour);
    out += static_cast<char>(cells_[i].state);
    out += static_cast<char>(cells_[i].tag);
  }
  return out;
}

void WorldModel::Load(std::string_view bytes) {
  if (bytes.size() != cells_.size() * 5) {
    throw std::invalid_argument("a world model of " + std::to_string(bytes.size()) +
                                " bytes (expected " + std::to_string(cells_.size() * 5) + ")");
  }
  Reset();
  for (size_t i = 0; i < cells_.size(); ++i) {
    const auto b = [&](size_t k) { return static_cast<uint8_t>(bytes[i * 5 + k]); };
    if (b(0)) Set(static_cast<int>(i), Cell{b(1), b(2), b(3), b(4)});
  }
}

GridCore WorldModel::Known(const MiniGridEnv& env) const {
  GridCore known = env.Core();
  for (int y = 0; y < known.height; ++y) {
    for (int x = 0; x < known.width; ++x) known.At(x, y) = Seen(x, y) ? At(x, y) : env::kGreyWall;
  }
  return known;
}

std::string DescribeKnown(const WorldModel& world, const MiniGridEnv& env) {
  const GridCore& g = env.Core();
  // (type order, colour, state) of every kind of object seen, once each.
  static constexpr std::array<uint8_t, 6> kOrder = {env::kDoor, env::kKey,  env::kBall,
                                                    env::kBox,  env::kLava, env::kGoal};
  std::vector<std::array<int, 3>> kinds;
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      if (!world.Seen(x, y)) continue;
      const Cell& c = world.At(x, y);
      const auto at = std::find(kOrder.begin(), kOrder.end(), c.type);
      if (at == kOrder.end()) continue;
      const bool coloured = c.type != env::kLava && c.type != env::kGoal;
      kinds.push_back({static_cast<int>(at - kOrder.begin()), coloured ? c.colour : 0,
                       c.type == env::kDoor ? c.state : 0});
    }
  }
  std::sort(kinds.begin(), kinds.end());
  kinds.erase(std::unique(kinds.begin(), kinds.end()), kinds.end());
  std::string out = "Seen so far: ";
  for (size_t i = 0; i < kinds.size(); ++i) {
    const uint8_t type = kOrder[kinds[i][0]];
    if (i) out += "; ";
    if (type == env::kLava) {
      out += "lava";
    } else if (type == env::kGoal) {
      out += "the green goal";
    } else {
      const bool is_open = type == env::kDoor && kinds[i][2] == env::kOpen;
      out += is_open ? "an " : "a ";
      if (type == env::kDoor) {
        out += kinds[i][2] == env::kLocked   ? "locked "
               : kinds[i][2] == env::kClosed ? "closed "
                                             : "open ";
      }
      out += std::string(env::ColourName(kinds[i][1])) + " " + env::TypeName(type);
    }
  }
  if (kinds.empty()) out += "nothing of note";
  out += ".\nCarrying: ";
  if (g.carrying.type == env::kEmpty) {
    out += "nothing";
  } else {
    out += std::string("a ") + env::ColourName(g.carrying.colour) + " " +
           env::TypeName(g.carrying.type);
  }
  out += ".\nMission: " + env.Mission();
  if (out.back() != '.') out += ".";
  return out;
}

bool Skill::CanStart(const MiniGridEnv& env, const WorldModel& world) const {
  const GridCore& g = env.Core();
  switch (kind) {
    case SkillKind::kExplore: return true;
    case SkillKind::kDrop: return g.carrying.type != env::kEmpty;
    case SkillKind::kGoToGoal:
      return !KnownCells(g, world, [](const Cell& c, int, int) {
                return c.type == env::kGoal;
              }).empty();
    case SkillKind::kOpen: {
      const auto doors = KnownCells(g, world, [&](const Cell& c, int, int) {
        return c.type == env::kDoor && (colour < 0 || c.colour == colour);
      });
      if (doors.empty()) return false;
      for (const env::Pos& d : doors) {
        const Cell& c = world.At(d.x, d.y);
        if (c.state != env::kLocked) return true;
        if (g.carrying.type == env::kKey && g.carrying.colour == c.colour) return true;
      }
      return false;
    }
    case SkillKind::kGoTo:
    case SkillKind::kPickup:
      return !KnownCells(g, world,
                         [&](const Cell& c, int, int) { return Matches(c, type, colour); })
                  .empty() ||
             (kind == SkillKind::kPickup && Matches(g.carrying, type, colour));
  }
  return false;
}

std::string SkillText(const Skill& s) {
  switch (s.kind) {
    case SkillKind::kExplore: return "explore";
    case SkillKind::kGoTo: return "go to " + ObjectWords(s.type, s.colour);
    case SkillKind::kPickup: return "pick up " + ObjectWords(s.type, s.colour);
    case SkillKind::kDrop: return "drop " + ObjectWords(s.type, s.colour);
    case SkillKind::kOpen: return "open " + ObjectWords(env::kDoor, s.colour);
    case SkillKind::kGoToGoal: return "go to the goal";
  }
  return "explore";
}

std::optional<Skill> ParseSkill(std::string_view text, std::string* why) {
  const std::string t = Lower(text);
  Skill s;
  for (int c = 0; c < env::kNumColours; ++c) {
    if (HasWord(t, env::ColourName(c))) {
      if (s.colour >= 0 && s.colour != c) {
        if (why) *why = Quoted(text, "names two colours");
        return std::nullopt;
      }
      s.colour = c;
    }
  }
  const struct {
    const char* word;
    uint8_t type;
  } kObjects[] = {{"key", env::kKey},   {"door", env::kDoor}, {"ball", env::kBall},
                  {"box", env::kBox},   {"goal", env::kGoal}, {"green square", env::kGoal},
                  {"exit", env::kGoal}, {"keys", env::kKey}};
  // The object named first ("go to the door next to the key" goes to the door).
  size_t first = std::string::npos;
  for (const auto& o : kObjects) {
    const size_t at = FindWord(t, o.word);
    if (at < first) first = at, s.type = o.type;
  }
  const auto any = [&](std::initializer_list<std::string_view> words) {
    for (std::string_view w : words) {
      if (HasWord(t, w)) return true;
    }
    return false;
  };
  if (any({"explore", "search", "look around", "look for", "find", "scout"})) {
    s = Skill{SkillKind::kExplore, 0, -1};
  } else if (any({"drop", "put down", "release", "place"})) {
    s.kind = SkillKind::kDrop;
  } else if (any({"open", "unlock", "toggle"})) {
    // A door named anywhere is what opens ("use the key to open the door").
    if (s.type != 0 && s.type != env::kDoor && !HasWord(t, "door")) {
      if (why) *why = Quoted(text, "opens something that is not a door");
      return std::nullopt;
    }
    s.kind = SkillKind::kOpen;
    s.type = env::kDoor;
  } else if (any({"pick up", "pickup", "pick", "grab", "get", "take", "collect", "fetch"}) &&
             s.type != env::kGoal && s.type != env::kDoor) {
    s.kind = SkillKind::kPickup;
  } else if (s.type == env::kGoal) {
    s = Skill{SkillKind::kGoToGoal, env::kGoal, -1};
  } else if (any({"go to", "go", "approach", "reach", "move to", "walk to", "navigate", "face",
                  "get to", "head to"})) {
    s.kind = SkillKind::kGoTo;
  } else {
    if (why)
      *why = Quoted(text,
                    "is none of the skills (explore, go to, pick up, drop, open, go to the goal)");
    return std::nullopt;
  }
  if ((s.kind == SkillKind::kGoTo || s.kind == SkillKind::kPickup) && s.type == 0) {
    if (why) *why = Quoted(text, "names no object");
    return std::nullopt;
  }
  return s;
}

Skill WithoutColour(Skill s) {
  s.colour = -1;
  return s;
}

bool SkillDone(const Skill& s, const MiniGridEnv& env) {
  const GridCore& g = env.Core();
  switch (s.kind) {
    case SkillKind::kExplore: return false;
    case SkillKind::kDrop: return g.carrying.type == env::kEmpty;
    case SkillKind::kPickup: return Matches(g.carrying, s.type, s.colour);
    case SkillKind::kGoToGoal: return g.At(g.AgentPos().x, g.AgentPos().y).type == env::kGoal;
    case SkillKind::kGoTo: {
      const env::Pos f = Ahead(g);
      return g.InGrid(f.x, f.y) && Matches(g.At(f.x, f.y), s.type, s.colour);
    }
    case SkillKind::kOpen:
      for (int y = 0; y < g.height; ++y) {
        for (int x = 0; x < g.width; ++x) {
          const Cell& c = g.At(x, y);
          if (c.type == env::kDoor && c.state == env::kOpen &&
              (s.colour < 0 || c.colour == s.colour)) {
            return true;
          }
        }
      }
      return false;
  }
  return false;
}

SkillStep SkillAction(const Skill& s, const MiniGridEnv& env, const WorldModel& world) {
  if (SkillDone(s, env)) return {SkillStatus::kDone, -1, ""};
  const GridCore& g = env.Core();
  const GridCore known = world.Known(env);
  const env::Pos ahead = Ahead(g);
  const Cell& front = g.InGrid(ahead.x, ahead.y) ? g.At(ahead.x, ahead.y) : env::kGreyWall;
  const env::Pos me = g.AgentPos();
  switch (s.kind) {
    case SkillKind::kExplore: {
      // Face the nearest cell not seen yet from a known walkable cell.
      std::vector<env::Pos> targets;
      for (int y = 0; y < g.height; ++y) {
        for (int x = 0; x < g.width; ++x) {
          if (!world.Seen(x, y)) targets.push_back({x, y});
        }
      }
      // Everything seen (full observability): nothing is left to explore, which is done.
      if (targets.empty()) return {SkillStatus::kDone, -1, ""};
      SkillStep step = Walk(known, targets, true, "an unseen cell");
      if (step.status == SkillStatus::kFailed) step.why = "nothing reachable is left to explore";
      if (step.status == SkillStatus::kDone) step = {SkillStatus::kRunning, env::kLeft, ""};
      return step;
    }
    case SkillKind::kDrop: {
      if (g.carrying.type == env::kEmpty) return {SkillStatus::kDone, -1, ""};
      if (front.type == env::kEmpty) return {SkillStatus::kRunning, env::kDrop, ""};
      const auto empty = KnownCells(known, world, [&](const Cell& c, int x, int y) {
        return c.type == env::kEmpty && !(x == me.x && y == me.y);
      });
      SkillStep step = Walk(known, empty, true, "an empty cell to drop onto");
      if (step.status == SkillStatus::kDone) step = {SkillStatus::kRunning, env::kDrop, ""};
      return step;
    }
    case SkillKind::kPickup: {
      const auto targets = KnownCells(
          known, world, [&](const Cell& c, int, int) { return Matches(c, s.type, s.colour); });
      if (g.carrying.type != env::kEmpty) {
        // Hands full of something else: put it down first, on a cell that does not wall the
        // target off (a corridor's next cell would), else anywhere.
        const auto keeps_way = [&](int x, int y) {
          GridCore after = known;
          after.At(x, y) = g.carrying;
          const env::DistanceField field(after, targets, true);
          return field.At(me.x, me.y, g.dir) != env::DistanceField::kUnreachable;
        };
        if (front.type == env::kEmpty && (targets.empty() || keeps_way(ahead.x, ahead.y))) {
          return {SkillStatus::kRunning, env::kDrop, ""};
        }
        auto empty = KnownCells(known, world, [&](const Cell& c, int x, int y) {
          return c.type == env::kEmpty && !(x == me.x && y == me.y);
        });
        if (!targets.empty()) {
          std::vector<env::Pos> safe;
          for (const env::Pos& p : empty) {
            if (keeps_way(p.x, p.y)) safe.push_back(p);
          }
          if (!safe.empty()) empty = std::move(safe);
        }
        SkillStep step = Walk(known, empty, true, "an empty cell to drop onto");
        if (step.status == SkillStatus::kDone) step = {SkillStatus::kRunning, env::kDrop, ""};
        return step;
      }
      if (Matches(front, s.type, s.colour)) return {SkillStatus::kRunning, env::kPickup, ""};
      SkillStep step = Walk(known, targets, true, ObjectWords(s.type, s.colour));
      if (step.status == SkillStatus::kDone) step = {SkillStatus::kRunning, env::kPickup, ""};
      return step;
    }
    case SkillKind::kOpen: {
      const auto closed = KnownCells(known, world, [&](const Cell& c, int, int) {
        return c.type == env::kDoor && c.state != env::kOpen &&
               (s.colour < 0 || c.colour == s.colour);
      });
      const bool facing = front.type == env::kDoor && front.state != env::kOpen &&
                          (s.colour < 0 || front.colour == s.colour);
      if (facing) {
        if (front.state == env::kLocked &&
            !(g.carrying.type == env::kKey && g.carrying.colour == front.colour)) {
          return {SkillStatus::kFailed, -1,
                  "the " + std::string(env::ColourName(front.colour)) +
                      " door is locked and the agent does not carry its key"};
        }
        return {SkillStatus::kRunning, env::kToggle, ""};
      }
      return Walk(known, closed, true, ObjectWords(env::kDoor, s.colour));
    }
    case SkillKind::kGoTo: {
      const auto targets = KnownCells(
          known, world, [&](const Cell& c, int, int) { return Matches(c, s.type, s.colour); });
      return Walk(known, targets, true, ObjectWords(s.type, s.colour));
    }
    case SkillKind::kGoToGoal: {
      const auto goals =
          KnownCells(known, world, [](const Cell& c, int, int) { return c.type == env::kGoal; });
      return Walk(known, goals, false, "the goal");
    }
  }
  return {SkillStatus::kFailed, -1, "unknown skill"};
}

void SkillRunner::Start(const Skill& skill, const WorldModel& world, int max_steps) {
  skill_ = skill;
  max_steps_ = max_steps;
  steps_ = 0;
  objects_at_start_ = world.ObjectsKnown();
}

SkillStep SkillRunner::Step(const MiniGridEnv& env, const WorldModel& world) {
  if (skill_.kind == SkillKind::kExplore && world.ObjectsKnown() > objects_at_start_) {
    return {SkillStatus::kDone, -1, ""};  // something new is in sight
  }
  SkillStep step = SkillAction(skill_, env, world);
  if (step.status != SkillStatus::kRunning) return step;
  if (steps_ >= max_steps_) {
    return {SkillStatus::kFailed, -1,
            Quoted(SkillText(skill_),
                   "took " + std::to_string(max_steps_) + " steps without finishing")};
  }
  ++steps_;
  return step;
}

}  // namespace mira::skills
