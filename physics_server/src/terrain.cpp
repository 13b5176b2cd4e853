#include "hannibal/physics_server/terrain.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "rng.hpp"

namespace hannibal::physics {

namespace {

using scenario::TerrainFeature;
using scenario::TerrainType;

constexpr double kPi = std::numbers::pi;
constexpr double kBoxDefaultWidth = 2.0;
constexpr double kRocksDefaultWidth = 1.0;
constexpr double kRockMinSide = 0.03;
constexpr double kRockMaxSide = 0.08;
constexpr double kBuried = 0.05;  // how far boxes and rocks reach below the ground
// Hills grid: samples per shortest wave and at most this apart, so the triangles stay
// within tens of microns of the analytic surface; the count is capped so the largest
// scenario stays a few MB.
constexpr double kHillsSamplesPerWave = 16.0;
constexpr double kHillsMaxSpacing = 0.01;  // m
constexpr double kHillsMaxSamples = 2.0e6;
constexpr std::uint64_t kHillsSeedSalt = 0x68696c6cULL;  // "hill"
constexpr std::uint64_t kRocksSeedSalt = 0x726f636bULL;  // "rock"

double gap_depth(const TerrainFeature& f) {
  return f.depth > 0.0 ? f.depth : Terrain::kDefaultGapDepth;
}

std::string where(const TerrainFeature& f, std::size_t i) {
  std::string s = "terrain[" + std::to_string(i) + "]";
  if (f.line > 0) s += " (line " + std::to_string(f.line) + ")";
  return s;
}

void require(bool ok, const TerrainFeature& f, std::size_t i, const char* what) {
  if (!ok) throw std::invalid_argument(where(f, i) + ": " + what);
}

bool finite_all(const TerrainFeature& f) {
  return std::isfinite(f.x) && std::isfinite(f.y) && std::isfinite(f.length) &&
         std::isfinite(f.width) && std::isfinite(f.height) && std::isfinite(f.depth) &&
         std::isfinite(f.angle_deg) && std::isfinite(f.density) && std::isfinite(f.max_height) &&
         std::isfinite(f.amplitude) && std::isfinite(f.wavelength);
}

double hills_width(const TerrainFeature& f) {
  return f.width > 0.0 ? f.width : scenario::kHillsDefaultWidth;
}

// 0 at d <= 0 (an edge), rising smoothly (zero slope at both ends) to 1 at d >= t.
double taper(double d, double t) noexcept {
  if (d <= 0.0) return 0.0;
  if (d >= t) return 1.0;
  return 0.5 - 0.5 * std::cos(kPi * d / t);
}

// Ramp and step contributions of the features to the ground (without trenches).
double slope_rise(const std::vector<TerrainFeature>& fs, double x) {
  double z = 0.0;
  for (const auto& f : fs) {
    if (f.type != TerrainType::slope) continue;
    const double run = std::clamp(x - f.x, 0.0, f.length);
    z += run * std::tan(f.angle_deg * kPi / 180.0);
  }
  return z;
}

// Cliff drops and trench depths for a point strictly inside a segment.
double drops(const std::vector<TerrainFeature>& fs, double x_mid) {
  double z = 0.0;
  double trench = 0.0;
  for (const auto& f : fs) {
    if (f.type == TerrainType::cliff && x_mid > f.x) z -= f.depth;
    if (f.type == TerrainType::gap && x_mid > f.x && x_mid < f.x + f.width) {
      trench = std::max(trench, gap_depth(f));
    }
  }
  return z - trench;
}

}  // namespace

HillsSurface::HillsSurface(const TerrainFeature& f, std::uint64_t seed) noexcept
    : x0_(f.x),
      x1_(f.x + f.length),
      y0_(f.y - 0.5 * hills_width(f)),
      y1_(f.y + 0.5 * hills_width(f)),
      taper_x_(0.5 * std::min(f.wavelength, f.length)),
      taper_y_(0.5 * std::min(f.wavelength, hills_width(f))),
      amplitude_(f.amplitude) {
  Rng rng(seed);
  for (Wave& w : waves_) {
    const double k = 2.0 * kPi / (f.wavelength * (0.8 + 0.4 * rng.uniform()));
    const double direction = kPi * rng.uniform();
    w = {k * std::cos(direction), k * std::sin(direction), 2.0 * kPi * rng.uniform()};
  }
}

double HillsSurface::rise(double x, double y) const noexcept {
  const double w =
      taper(std::min(x - x0_, x1_ - x), taper_x_) * taper(std::min(y - y0_, y1_ - y), taper_y_);
  if (w == 0.0) return 0.0;
  double s = 0.0;
  for (const Wave& v : waves_) s += std::sin(v.kx * x + v.ky * y + v.phase);
  return amplitude_ * w * 0.5 * (1.0 + s / kWaves);
}

double TerrainHeightfield::at(double x, double y) const noexcept {
  const double u = (x - x0) / dx;
  const double v = (y - y0) / dy;
  if (!(u >= 0.0 && v >= 0.0 && u <= nx - 1 && v <= ny - 1)) return -1e9;
  const int i = std::min(static_cast<int>(u), nx - 2);
  const int j = std::min(static_cast<int>(v), ny - 2);
  const double fu = u - i;
  const double fv = v - j;
  const auto sample = [this](int a, int b) {
    return z[static_cast<std::size_t>(b) * static_cast<std::size_t>(nx) +
             static_cast<std::size_t>(a)];
  };
  const double h00 = sample(i, j);
  const double h10 = sample(i + 1, j);
  const double h01 = sample(i, j + 1);
  const double h11 = sample(i + 1, j + 1);
  if (fu + fv <= 1.0) return h00 + fu * (h10 - h00) + fv * (h01 - h00);
  return h11 + (1.0 - fu) * (h01 - h11) + (1.0 - fv) * (h10 - h11);
}

Terrain::Terrain(const std::vector<TerrainFeature>& features, std::uint64_t seed) {
  double max_depth = 0.0;
  double far = 0.0;
  double near = 0.0;
  for (std::size_t i = 0; i < features.size(); ++i) {
    const auto& f = features[i];
    require(finite_all(f), f, i, "values must be finite");
    switch (f.type) {
      case TerrainType::box:
        require(f.length > 0.0 && f.height > 0.0, f, i, "box needs length > 0 and height > 0");
        far = std::max(far, f.x + f.length);
        break;
      case TerrainType::gap:
        require(f.width > 0.0, f, i, "gap needs width > 0");
        max_depth += gap_depth(f);
        far = std::max(far, f.x + f.width);
        break;
      case TerrainType::cliff:
        require(f.depth > 0.0, f, i, "cliff needs depth > 0");
        max_depth += f.depth;
        far = std::max(far, f.x);
        break;
      case TerrainType::slope:
        require(f.length > 0.0 && std::abs(f.angle_deg) < 60.0, f, i,
                "slope needs length > 0 and |angle_deg| < 60");
        max_depth += f.length * std::abs(std::tan(f.angle_deg * kPi / 180.0));
        far = std::max(far, f.x + f.length);
        break;
      case TerrainType::rocks:
        require(f.length > 0.0 && f.density > 0.0 && f.max_height > 0.0, f, i,
                "rocks need length > 0, density > 0 and max_height > 0");
        far = std::max(far, f.x + f.length);
        break;
      case TerrainType::hills:
        require(f.length > 0.0 && f.amplitude > 0.0 && f.wavelength > 0.0, f, i,
                "hills need length > 0, amplitude > 0 and wavelength > 0");
        near = std::min(near, f.x);
        far = std::max(far, f.x + f.length);
        break;
    }
  }
  // The ground reaches under hills that start behind the usual 20 m.
  min_x_ = std::min(-kBehind, near - 1.0);
  max_x_ = far + kBeyond;

  // Ground: break x at every feature edge, one box per piece.
  std::vector<double> xs{min_x_, max_x_};
  for (const auto& f : features) {
    switch (f.type) {
      case TerrainType::gap:
        xs.push_back(f.x);
        xs.push_back(f.x + f.width);
        break;
      case TerrainType::cliff: xs.push_back(f.x); break;
      case TerrainType::slope:
        xs.push_back(f.x);
        xs.push_back(f.x + f.length);
        break;
      default: break;
    }
  }
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
  xs.erase(
      std::remove_if(xs.begin(), xs.end(), [this](double x) { return x < min_x_ || x > max_x_; }),
      xs.end());
  const double thickness = 1.0 + max_depth;
  for (std::size_t i = 0; i + 1 < xs.size(); ++i) {
    const double x0 = xs[i];
    const double x1 = xs[i + 1];
    const double d = drops(features, 0.5 * (x0 + x1));
    const double z0 = slope_rise(features, x0) + d;
    const double z1 = slope_rise(features, x1) + d;
    segments_.push_back({x0, x1, z0, z1});
    const double pitch = std::atan2(z1 - z0, x1 - x0);
    const double half_len = 0.5 * std::hypot(x1 - x0, z1 - z0);
    // Centre = middle of the top line, moved half the thickness down along the normal.
    const double nx = -std::sin(pitch);
    const double nz = std::cos(pitch);
    TerrainBox b;
    b.center = {0.5 * (x0 + x1) - 0.5 * thickness * nx, 0.0,
                0.5 * (z0 + z1) - 0.5 * thickness * nz};
    b.half_extents = {half_len, kGroundHalfWidth, 0.5 * thickness};
    b.pitch = pitch;
    boxes_.push_back(b);
  }

  // Boxes and rocks stand on the ground.
  auto lowest_ground = [this](double x0, double x1) {
    double z = std::min(ground(x0), ground(x1));
    for (const auto& s : segments_) {
      if (s.x0 > x0 && s.x0 < x1) z = std::min({z, s.z0, ground(s.x0 - 1e-9)});
    }
    return z;
  };
  for (std::size_t i = 0; i < features.size(); ++i) {
    const auto& f = features[i];
    if (f.type == TerrainType::box) {
      const double width = f.width > 0.0 ? f.width : kBoxDefaultWidth;
      const double top = ground(f.x + 0.5 * f.length) + f.height;
      const double bottom = lowest_ground(f.x, f.x + f.length) - kBuried;
      TerrainBox b;
      b.center = {f.x + 0.5 * f.length, f.y, 0.5 * (top + bottom)};
      b.half_extents = {0.5 * f.length, 0.5 * width, 0.5 * (top - bottom)};
      b.feature = static_cast<int>(i);
      boxes_.push_back(b);
    } else if (f.type == TerrainType::rocks) {
      const double width = f.width > 0.0 ? f.width : kRocksDefaultWidth;
      const std::uint64_t rock_seed =
          f.seed != 0 ? f.seed : mix_seed(seed, kRocksSeedSalt + static_cast<std::uint64_t>(i));
      Rng rng(rock_seed);
      const double area = f.length * width;
      const auto n = static_cast<long>(std::llround(f.density * area));
      for (long k = 0; k < n; ++k) {
        const double cx = f.x + rng.uniform() * f.length;
        const double cy = f.y + (rng.uniform() - 0.5) * width;
        const double sx = kRockMinSide + rng.uniform() * (kRockMaxSide - kRockMinSide);
        const double sy = kRockMinSide + rng.uniform() * (kRockMaxSide - kRockMinSide);
        const double h = (0.25 + 0.75 * rng.uniform()) * f.max_height;
        const double yaw = rng.uniform() * 0.5 * kPi;
        const double g = ground(cx);
        const double top = g + h;
        const double bottom = g - kBuried;
        TerrainBox b;
        b.center = {cx, cy, 0.5 * (top + bottom)};
        b.half_extents = {0.5 * sx, 0.5 * sy, 0.5 * (top - bottom)};
        b.yaw = yaw;
        b.feature = static_cast<int>(i);
        boxes_.push_back(b);
      }
    } else if (f.type == TerrainType::hills) {
      add_hills(f, i, seed);
    }
  }
}

void Terrain::add_hills(const TerrainFeature& f, std::size_t index, std::uint64_t seed) {
  const double width = hills_width(f);
  TerrainHeightfield hf;
  hf.feature = static_cast<int>(index);
  hf.surface = HillsSurface(f, f.seed != 0 ? f.seed : mix_seed(seed, kHillsSeedSalt + index));
  const double spacing =
      std::max(std::min(kHillsMaxSpacing, 0.8 * f.wavelength / kHillsSamplesPerWave),
               std::sqrt(f.length * width / kHillsMaxSamples));
  hf.nx = 1 + std::max(1, static_cast<int>(std::ceil(f.length / spacing)));
  hf.ny = 1 + std::max(1, static_cast<int>(std::ceil(width / spacing)));
  hf.dx = f.length / (hf.nx - 1);
  hf.dy = width / (hf.ny - 1);
  hf.x0 = f.x;
  hf.y0 = f.y - 0.5 * width;
  hf.z.resize(static_cast<std::size_t>(hf.nx) * static_cast<std::size_t>(hf.ny));
  hf.min_z = 1e300;
  hf.max_z = -1e300;
  for (int j = 0; j < hf.ny; ++j) {
    for (int i = 0; i < hf.nx; ++i) {
      const double x = hf.x0 + i * hf.dx;
      const double y = hf.y0 + j * hf.dy;
      const double z = ground(x) + hf.surface.rise(x, y);
      hf.z[static_cast<std::size_t>(j) * static_cast<std::size_t>(hf.nx) +
           static_cast<std::size_t>(i)] = z;
      hf.min_z = std::min(hf.min_z, z);
      hf.max_z = std::max(hf.max_z, z);
    }
  }
  heightfields_.push_back(std::move(hf));
}

double Terrain::ground(double x) const noexcept {
  for (const auto& s : segments_) {
    if (x >= s.x0 && x <= s.x1) {
      const double u = s.x1 > s.x0 ? (x - s.x0) / (s.x1 - s.x0) : 0.0;
      return s.z0 + u * (s.z1 - s.z0);
    }
  }
  return -1e9;
}

double Terrain::height(double x, double y) const noexcept {
  double best = -1e9;
  for (const auto& b : boxes_) {
    const double dx = x - b.center.x;
    const double dy = y - b.center.y;
    if (b.pitch != 0.0) {
      // Top face: centre + R(u, v, hz) with R taking local x to (cos p, 0, sin p).
      const double c = std::cos(b.pitch);
      const double s = std::sin(b.pitch);
      const double u = (dx + b.half_extents.z * s) / c;
      if (std::abs(u) > b.half_extents.x || std::abs(dy) > b.half_extents.y) continue;
      best = std::max(best, b.center.z + u * s + b.half_extents.z * c);
    } else {
      const double c = std::cos(b.yaw);
      const double s = std::sin(b.yaw);
      const double lx = c * dx + s * dy;
      const double ly = -s * dx + c * dy;
      if (std::abs(lx) > b.half_extents.x || std::abs(ly) > b.half_extents.y) continue;
      best = std::max(best, b.center.z + b.half_extents.z);
    }
  }
  for (const auto& hf : heightfields_) best = std::max(best, hf.at(x, y));
  return best;
}

}  // namespace hannibal::physics
