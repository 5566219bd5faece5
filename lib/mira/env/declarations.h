// The env declarations the registry lists (registry.cpp), each defined in its env's own file
// next to its level generator, and what they share.
#pragma once

#include <string>

#include "mira/env/env.h"

namespace mira::env {

EnvDescription DoorKeyDescription();            // doorkey.cpp
EnvDescription LavaCrossingDescription();       // lavacrossing.cpp
EnvDescription RedBlueDoorsDescription();       // redbluedoors.cpp
EnvDescription RedBallDescription();            // redball.cpp
EnvDescription DistractedDoorKeyDescription();  // distracted_doorkey.cpp
EnvDescription FrozenLakeDescription();         // frozenlake.cpp

// What every MiniGrid-family env shares (minigrid.cpp): its actions and their words, the
// observation modes, the legend of its pictures, MiniGridEnv as its maker.
EnvDescription MiniGridDescription();

// Throws ParamError(param, message).
[[noreturn]] void ParamFail(const std::string& param, const std::string& message);
// Throws ParamError for p.size: "<env> size must be <allowed>, got <size>".
[[noreturn]] void SizeError(const EnvParams& p, const std::string& allowed);

}  // namespace mira::env
