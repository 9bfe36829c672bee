// The small fixed-size types the engine uses everywhere.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace magalign {
using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;
}  // namespace magalign
