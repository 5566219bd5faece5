// The env registry: the list of envs (each declared in its own file), parameter validation with
// defaults, and construction.
#include <algorithm>
#include <string>

#include "mira/core/check.h"
#include "mira/env/declarations.h"
#include "mira/env/env.h"

namespace mira::env {
namespace {

std::vector<EnvDescription> MakeDescriptions() {
  return {DoorKeyDescription(), LavaCrossingDescription(),      RedBlueDoorsDescription(),
          RedBallDescription(), DistractedDoorKeyDescription(), FrozenLakeDescription()};
}

// "a, b and c".
std::string JoinAnd(const std::vector<std::string>& names) {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) {
    out += (i == 0 ? "" : i + 1 == names.size() ? " and " : ", ") + names[i];
  }
  return out;
}

bool IsUnset(const EnvParams& p, const ParamField& f) {
  return f.int_member != nullptr ? p.*f.int_member == f.int_unset
                                 : p.*f.bool_member == f.bool_unset;
}

}  // namespace

bool EnvDescription::Reads(const std::string& param) const {
  return std::any_of(params.begin(), params.end(),
                     [&](const ParamDoc& p) { return p.name == param; });
}

void ParamFail(const std::string& param, const std::string& message) {
  throw ParamError(param, message);
}

void SizeError(const EnvParams& p, const std::string& allowed) {
  ParamFail("size", p.name + " size must be " + allowed + ", got " + std::to_string(p.size));
}

const std::vector<EnvDescription>& ListEnvs() {
  static const std::vector<EnvDescription> kList = MakeDescriptions();
  return kList;
}

const EnvDescription* FindEnv(const std::string& name) {
  for (const EnvDescription& d : ListEnvs()) {
    if (d.name == name) return &d;
  }
  return nullptr;
}

const EnvDescription& DescribeEnv(const std::string& name) {
  const EnvDescription* d = FindEnv(name);
  MIRA_CHECK(d != nullptr, "unknown env '" + name + "'");
  return *d;
}

EnvParams ResolveParams(const EnvParams& params) {
  EnvParams p = params;
  const EnvDescription* d = FindEnv(p.name);
  if (d == nullptr) {
    std::string known;
    for (const EnvDescription& e : ListEnvs()) known += (known.empty() ? "" : ", ") + e.name;
    ParamFail("name", "unknown env '" + p.name + "'; known envs: " + known);
  }
  if (p.max_steps < 0) {
    ParamFail("max_steps",
              "max_steps must be >= 0 (0 = the env's default), got " + std::to_string(p.max_steps));
  }
  // A parameter the env does not read must keep its "unset" value.
  for (const ParamField& f : ParamFields()) {
    if (d->Reads(f.name) || IsUnset(p, f)) continue;
    std::vector<std::string> readers;
    for (const EnvDescription& e : ListEnvs()) {
      if (e.Reads(f.name)) readers.push_back(e.name);
    }
    ParamFail(f.name, f.name + " does not apply to " + p.name +
                          (readers.empty() ? "" : " (only " + JoinAnd(readers) + ")"));
  }
  d->resolve(p);
  return p;
}

std::unique_ptr<Env> MakeEnv(const EnvParams& params) {
  const EnvParams p = ResolveParams(params);
  return DescribeEnv(p.name).make(p);
}

EnvParams DeterministicParams(const EnvParams& params) {
  EnvParams p = params;
  const EnvDescription* d = FindEnv(p.name);
  if (d != nullptr && d->make_deterministic != nullptr) d->make_deterministic(p);
  return p;
}

const std::vector<std::string>& ActionNames(const std::string& env_name) {
  return DescribeEnv(env_name).action_names;
}

}  // namespace mira::env
