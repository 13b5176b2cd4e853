// The 16-bit grid of each sensor channel (paper §2.2: the satellites digitise every
// sensor): the value of one count, so the range is ±32768 counts. Physics quantises to it;
// a controller refuses a reading outside it (cluster/sample_checks.hpp).
#pragma once

#include <numbers>

namespace hannibal::model::sensor_scale {

inline constexpr double kAngle =
    std::numbers::pi / 32768.0;                   // rad: ±π (joints, inclinometer, spine)
inline constexpr double kExtension = 1e-5;        // m: ±0.328 m (extension joint position)
inline constexpr double kAngularVelocity = 1e-3;  // rad/s: ±32.8 rad/s
inline constexpr double kLinearVelocity = 1e-4;   // m/s: ±3.28 m/s (extension velocity)
inline constexpr double kForce = 0.01;            // N: ±328 N (load, horizontal force)
inline constexpr double kAnkle = 1e-6;            // m: ±32.8 mm (ankle pad compression)

// The largest magnitude a channel with this LSB can report.
constexpr double full_scale(double lsb) noexcept {
  return 32768.0 * lsb;
}

}  // namespace hannibal::model::sensor_scale
