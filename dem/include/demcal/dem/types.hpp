#pragma once
// Small vector and tensor types shared by the DEM engine.
#include <Eigen/Core>

namespace demcal::dem {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

}  // namespace demcal::dem
