// The untimed set-up of the harness, in its own translation unit (setup.cpp): the URDF parser's
// headers and templates are the heaviest part of the build, and this way they compile in
// parallel with the timing code (bench.cpp) and only when setup.cpp changes.
#pragma once
#include <pinocchio/multibody/fwd.hpp>

#include <string>

// Builds `model` from the URDF file at `path` (pinocchio::urdf::buildModel, fixed base).
void load_urdf(const std::string & path, pinocchio::Model & model);
