// Terrain geometry from the scenario's `terrain` list, as a set of static boxes. Pure
// C++ (no Bullet): the World turns every box and heightfield into a Bullet collision
// object, and height() answers from the very same boxes and samples, so the two cannot
// disagree.
//
// Placement (x is metres ahead of the start; the robot starts at the origin facing +x;
// every feature begins at its x, the edge the robot meets first):
//   box    x .. x+length along x, centred on y, `width` across (<= 0: 2 m), `height` tall
//          above the ground under its centre (its flat top is at ground(x+length/2)+height)
//   gap    a trench across the whole path from x to x+width, `depth` deep (<= 0: 0.2 m)
//   cliff  the ground ends at x and continues `depth` lower beyond it
//   slope  from x to x+length the ground rises by tan(angle_deg) per metre (negative =
//          decline), then stays flat at the new height
//   rocks  round(density·length·width) boxes scattered uniformly over x..x+length,
//          centred on y, `width` across (<= 0: 1 m); footprint sides 0.03–0.08 m, random
//          yaw, height 0.25–1 × max_height above the ground; `seed` 0 = derived from the
//          world seed and the feature's index. The same seed gives the same rocks.
//   hills  an undulating heightfield over x..x+length, centred on y, `width` across
//          (<= 0: scenario::kHillsDefaultWidth): amplitude·taper·(1 + s)/2 above the
//          ground, s the mean of four sinusoids of wavelength 0.8–1.2 × `wavelength`
//          with directions and phases from `seed` (0 = derived from the world seed and
//          the feature's index), taper rising from 0 at the edges to 1 half a
//          wavelength in, so the hills join the ground without a step and never rise
//          more than `amplitude` above it. The same seed gives the same hills.
// Gaps, cliffs and slopes change the ground; boxes, rocks and hills stand on it. The
// ground is 20 m wide (|y| <= 10 m) and runs from 20 m behind the start to 30 m past the
// last feature.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "hannibal/model/robot_model.hpp"
#include "hannibal/scenario/scenario.hpp"

namespace hannibal::physics {

// A static box: centre, half extents in its own frame, and an orientation that is either
// a pitch (ground segments: the top rises towards +x by tan(pitch)) or a yaw (rocks).
struct TerrainBox {
  model::Vec3 center;
  model::Vec3 half_extents;
  double pitch = 0.0;  // rad, rotation that tilts local +x up (i.e. about -y)
  double yaw = 0.0;    // rad, about +z
  int feature = -1;    // index into the scenario list; -1 for plain ground
};

// The analytic surface of a hills feature: its rise above the ground at (x, y).
class HillsSurface {
 public:
  HillsSurface() = default;  // flat: no rise anywhere
  // `seed` is the feature's own (already derived from the world's when it is 0).
  HillsSurface(const scenario::TerrainFeature& f, std::uint64_t seed) noexcept;
  double rise(double x, double y) const noexcept;

 private:
  struct Wave {
    double kx, ky, phase;  // rad/m, rad/m, rad
  };
  static constexpr int kWaves = 4;
  std::array<Wave, kWaves> waves_{};
  double x0_ = 0.0, x1_ = 0.0, y0_ = 0.0, y1_ = 0.0;
  double taper_x_ = 0.0, taper_y_ = 0.0;
  double amplitude_ = 0.0;
};

// A hills feature sampled on a regular grid: the heights Bullet's heightfield is built
// from. at() interpolates them on the triangles btHeightfieldTerrainShape makes (each
// cell split along its diagonal from sample (i+1, j) to (i, j+1)), so the two agree.
struct TerrainHeightfield {
  double x0 = 0.0, y0 = 0.0;  // world position of sample (0, 0)
  double dx = 0.0, dy = 0.0;  // spacing along x and y
  int nx = 0, ny = 0;         // samples along x and y, each >= 2
  std::vector<double> z;      // world heights; z[j * nx + i] is at (x0 + i·dx, y0 + j·dy)
  double min_z = 0.0, max_z = 0.0;
  int feature = -1;  // index into the scenario list
  HillsSurface surface;
  // Height of the sampled surface at (x, y); -1e9 outside the grid.
  double at(double x, double y) const noexcept;
};

class Terrain {
 public:
  static constexpr double kGroundHalfWidth = 10.0;
  static constexpr double kBehind = 20.0;
  static constexpr double kBeyond = 30.0;
  static constexpr double kDefaultGapDepth = 0.2;

  // Throws std::invalid_argument for a feature whose sizes are not finite or not
  // positive where they must be (box length/height, slope length, rocks length/density/
  // max_height, gap width, cliff depth, hills length/amplitude/wavelength).
  Terrain(const std::vector<scenario::TerrainFeature>& features, std::uint64_t seed);

  const std::vector<TerrainBox>& boxes() const noexcept { return boxes_; }
  const std::vector<TerrainHeightfield>& heightfields() const noexcept { return heightfields_; }
  // Height of the highest terrain surface at (x, y); -1e9 outside the ground.
  double height(double x, double y) const noexcept;
  // The ground alone (gaps, cliffs, slopes; no boxes, rocks or hills) at x.
  double ground(double x) const noexcept;
  // True if the ground is one flat piece at z = 0 (no gap, cliff or slope): the World
  // then uses a plane for it, which is cheaper to collide with than a box.
  bool flat_ground() const noexcept {
    return segments_.size() == 1 && segments_[0].z0 == 0.0 && segments_[0].z1 == 0.0;
  }
  // Extent of the ground along x.
  double min_x() const noexcept { return min_x_; }
  double max_x() const noexcept { return max_x_; }

 private:
  struct Segment {
    double x0, x1, z0, z1;
  };
  void add_hills(const scenario::TerrainFeature& f, std::size_t index, std::uint64_t seed);
  std::vector<Segment> segments_;
  std::vector<TerrainBox> boxes_;
  std::vector<TerrainHeightfield> heightfields_;
  double min_x_ = 0.0;
  double max_x_ = 0.0;
};

}  // namespace hannibal::physics
