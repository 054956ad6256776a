// See setup.hpp.
#include "setup.hpp"

#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>

void load_urdf(const std::string & path, pinocchio::Model & model)
{
  pinocchio::urdf::buildModel(path, model);
}
