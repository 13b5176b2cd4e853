// Each terrain type puts its geometry where the scenario says: checked against the
// feature's own numbers, both on the Terrain description and by ray casts into Bullet.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <stdexcept>

#include <gtest/gtest.h>

#include "hannibal/physics_server/terrain.hpp"
#include "hannibal/physics_server/world.hpp"

namespace hp = hannibal::physics;
namespace hs = hannibal::scenario;

namespace {

hs::TerrainFeature feature(hs::TerrainType t) {
  hs::TerrainFeature f;
  f.type = t;
  return f;
}

// The robot stands at the origin; features ahead of it do not touch it.
hp::World world(const std::vector<hs::TerrainFeature>& terrain, std::uint64_t seed = 1) {
  return hp::World(hannibal::model::kHannibal, hs::PhysicsConfig{}, terrain, seed);
}

// Terrain height and Bullet's ray agree and equal `expected`.
void expect_height(const hp::World& w, double x, double y, double expected) {
  EXPECT_NEAR(w.terrain_height(x, y), expected, 1e-9) << "at x=" << x << " y=" << y;
  const auto ray = w.raycast_height(x, y);
  ASSERT_TRUE(ray.has_value()) << "at x=" << x << " y=" << y;
  EXPECT_NEAR(*ray, expected, 1e-6) << "ray at x=" << x << " y=" << y;
}

}  // namespace

TEST(Terrain, FlatGroundWithoutFeatures) {
  const hp::World w = world({});
  for (double x : {-5.0, 0.0, 0.7, 20.0}) expect_height(w, x, 0.3, 0.0);
  EXPECT_TRUE(w.terrain().flat_ground());
}

TEST(Terrain, BoxStandsWhereTheScenarioSays) {
  auto f = feature(hs::TerrainType::box);
  f.x = 0.6;
  f.y = 0.1;
  f.length = 0.05;
  f.width = 0.40;
  f.height = 0.03;
  const hp::World w = world({f});
  expect_height(w, 0.625, 0.1, 0.03);     // centre
  expect_height(w, 0.6005, 0.29, 0.03);   // just inside the near-left corner
  expect_height(w, 0.6495, -0.09, 0.03);  // just inside the far-right corner
  expect_height(w, 0.5995, 0.1, 0.0);     // just before it
  expect_height(w, 0.6505, 0.1, 0.0);     // just after it
  expect_height(w, 0.625, 0.31, 0.0);     // beside it
  expect_height(w, 0.625, -0.11, 0.0);
}

TEST(Terrain, GapIsATrenchAcrossThePath) {
  auto f = feature(hs::TerrainType::gap);
  f.x = 0.8;
  f.width = 0.05;  // depth 0: the default 0.2 m
  const hp::World w = world({f});
  expect_height(w, 0.79, 0.0, 0.0);
  expect_height(w, 0.801, 0.0, -hp::Terrain::kDefaultGapDepth);
  expect_height(w, 0.825, 3.0, -hp::Terrain::kDefaultGapDepth);  // across the whole path
  expect_height(w, 0.849, -1.0, -hp::Terrain::kDefaultGapDepth);
  expect_height(w, 0.851, 0.0, 0.0);

  f.depth = 0.05;
  const hp::World shallow = world({f});
  expect_height(shallow, 0.825, 0.0, -0.05);
}

TEST(Terrain, CliffDropsTheGroundBeyondItsEdge) {
  auto f = feature(hs::TerrainType::cliff);
  f.x = 1.0;
  f.depth = 0.10;
  const hp::World w = world({f});
  expect_height(w, 0.999, 0.0, 0.0);
  expect_height(w, 1.001, 0.0, -0.10);
  expect_height(w, 5.0, 2.0, -0.10);
}

TEST(Terrain, SlopeRisesOverItsLengthThenStaysFlat) {
  for (double angle : {10.0, -15.0}) {
    auto f = feature(hs::TerrainType::slope);
    f.x = 0.3;
    f.length = 0.6;
    f.angle_deg = angle;
    const hp::World w = world({f});
    const double t = std::tan(angle * std::numbers::pi / 180.0);
    expect_height(w, 0.29, 0.0, 0.0);
    expect_height(w, 0.45, 0.0, 0.15 * t);
    expect_height(w, 0.6, 0.5, 0.3 * t);
    expect_height(w, 0.89, 0.0, 0.59 * t);
    expect_height(w, 0.91, 0.0, 0.6 * t);
    expect_height(w, 3.0, 0.0, 0.6 * t);
  }
}

TEST(Terrain, FeaturesCombine) {
  auto slope = feature(hs::TerrainType::slope);
  slope.x = 0.5;
  slope.length = 0.5;
  slope.angle_deg = 10.0;
  auto box = feature(hs::TerrainType::box);
  box.x = 1.2;
  box.length = 0.1;
  box.width = 0.3;
  box.height = 0.04;
  auto gap = feature(hs::TerrainType::gap);
  gap.x = 1.5;
  gap.width = 0.1;
  gap.depth = 0.1;
  const hp::World w = world({slope, box, gap});
  const double top = 0.5 * std::tan(10.0 * std::numbers::pi / 180.0);
  expect_height(w, 1.1, 0.0, top);
  expect_height(w, 1.25, 0.0, top + 0.04);  // the box stands on the raised ground
  expect_height(w, 1.55, 0.0, top - 0.1);   // the trench is cut into it
  expect_height(w, 1.7, 0.0, top);
}

TEST(Terrain, RocksAreSeededAndInsideTheirArea) {
  auto f = feature(hs::TerrainType::rocks);
  f.x = 0.5;
  f.y = 0.2;
  f.length = 1.0;
  f.width = 0.6;
  f.density = 30.0;
  f.max_height = 0.03;
  const hp::Terrain t(std::vector<hs::TerrainFeature>{f}, 7);
  int rocks = 0;
  for (const auto& b : t.boxes()) {
    if (b.feature != 0) continue;
    ++rocks;
    EXPECT_GE(b.center.x, f.x);
    EXPECT_LE(b.center.x, f.x + f.length);
    EXPECT_GE(b.center.y, f.y - f.width / 2);
    EXPECT_LE(b.center.y, f.y + f.width / 2);
    const double top = b.center.z + b.half_extents.z;
    EXPECT_GT(top, 0.0);
    EXPECT_LE(top, f.max_height + 1e-12);
    EXPECT_NEAR(t.height(b.center.x, b.center.y), top,
                1e-12 + 0.03);  // a taller neighbour may overlap
    EXPECT_GE(t.height(b.center.x, b.center.y), top - 1e-12);
  }
  EXPECT_EQ(rocks, 18);  // density · length · width

  // Same seed: same rocks; another seed: other rocks; a feature seed overrides.
  const hp::Terrain same(std::vector<hs::TerrainFeature>{f}, 7);
  const hp::Terrain other(std::vector<hs::TerrainFeature>{f}, 8);
  ASSERT_EQ(same.boxes().size(), t.boxes().size());
  for (std::size_t i = 0; i < t.boxes().size(); ++i) {
    EXPECT_EQ(same.boxes()[i].center, t.boxes()[i].center);
  }
  EXPECT_NE(other.boxes().back().center, t.boxes().back().center);
  f.seed = 42;
  const hp::Terrain a(std::vector<hs::TerrainFeature>{f}, 7);
  const hp::Terrain b(std::vector<hs::TerrainFeature>{f}, 8);
  EXPECT_EQ(a.boxes().back().center, b.boxes().back().center);

  // Bullet has them too: a ray onto a rock's centre stops on its top.
  f.seed = 0;
  const hp::World w = world({f}, 7);
  for (const auto& rock : w.terrain().boxes()) {
    if (rock.feature != 0) continue;
    expect_height(w, rock.center.x, rock.center.y, w.terrain_height(rock.center.x, rock.center.y));
    EXPECT_GT(w.terrain_height(rock.center.x, rock.center.y), 0.0);
  }
}

hs::TerrainFeature hills(double x, double length, double amplitude, double wavelength) {
  auto f = feature(hs::TerrainType::hills);
  f.x = x;
  f.length = length;
  f.width = 0.8;
  f.amplitude = amplitude;
  f.wavelength = wavelength;
  return f;
}

TEST(Terrain, HillsFollowTheirSurfaceInTheTerrainAndInBullet) {
  auto f = hills(0.5, 1.5, 0.03, 0.4);
  f.y = 0.1;
  const hp::World w = world({f}, 3);
  ASSERT_EQ(w.terrain().heightfields().size(), 1u);
  const hp::TerrainHeightfield& hf = w.terrain().heightfields()[0];
  EXPECT_EQ(hf.feature, 0);
  EXPECT_TRUE(w.terrain().flat_ground()) << "hills leave the ground a plane";
  double lowest = 1.0;
  double highest = -1.0;
  for (double x = 0.5; x <= 2.0; x += 0.0137) {
    for (double y = -0.3; y <= 0.5; y += 0.0291) {
      const double analytic = hf.surface.rise(x, y);
      EXPECT_GE(analytic, 0.0);
      EXPECT_LE(analytic, f.amplitude);
      // The triangulated samples stay within tens of microns of the analytic surface...
      EXPECT_NEAR(w.terrain_height(x, y), analytic, 1e-4) << "at x=" << x << " y=" << y;
      // ...and Bullet's heightfield is those very triangles.
      const auto ray = w.raycast_height(x, y);
      ASSERT_TRUE(ray.has_value());
      EXPECT_NEAR(*ray, w.terrain_height(x, y), 1e-6) << "ray at x=" << x << " y=" << y;
      lowest = std::min(lowest, analytic);
      highest = std::max(highest, analytic);
    }
  }
  EXPECT_GT(highest - lowest, 0.5 * f.amplitude) << "the hills undulate";
  // Zero at every edge and beyond, so they join the flat ground.
  for (double y : {-0.3, 0.1, 0.5}) {
    expect_height(w, 0.5, y, 0.0);
    expect_height(w, 2.0, y, 0.0);
    expect_height(w, 0.45, y, 0.0);
    expect_height(w, 2.05, y, 0.0);
  }
  for (double x : {0.7, 1.2, 1.9}) {
    expect_height(w, x, -0.3, 0.0);
    expect_height(w, x, 0.5, 0.0);
    expect_height(w, x, 0.6, 0.0);
  }
}

TEST(Terrain, HillsAreSeeded) {
  const auto f = hills(0.5, 1.0, 0.02, 0.5);
  const auto samples = [](const hs::TerrainFeature& g, std::uint64_t seed) {
    return hp::Terrain(std::vector<hs::TerrainFeature>{g}, seed).heightfields().at(0).z;
  };
  EXPECT_EQ(samples(f, 7), samples(f, 7));
  EXPECT_NE(samples(f, 7), samples(f, 8));
  auto own = f;
  own.seed = 42;
  EXPECT_EQ(samples(own, 7), samples(own, 8)) << "a feature seed overrides the world's";
  EXPECT_NE(samples(own, 7), samples(f, 7));
}

TEST(Terrain, HillsLieOnTheGroundBelowThem) {
  auto slope = feature(hs::TerrainType::slope);
  slope.x = 0.3;
  slope.length = 2.0;
  slope.angle_deg = 5.0;
  const auto f = hills(0.5, 1.0, 0.02, 0.5);
  const hp::World w = world({slope, f});
  const hp::TerrainHeightfield& hf = w.terrain().heightfields().at(0);
  for (double x : {0.6, 0.93, 1.31}) {
    const double ground = (x - 0.3) * std::tan(5.0 * std::numbers::pi / 180.0);
    EXPECT_NEAR(w.terrain_height(x, 0.05), ground + hf.surface.rise(x, 0.05), 1e-4);
    EXPECT_NEAR(*w.raycast_height(x, 0.05), w.terrain_height(x, 0.05), 1e-6);
  }
}

TEST(Terrain, TheRobotStandsOnHills) {
  // Hills under the start: each foot that touches rests one radius above the surface
  // below it, which differs from foot to foot.
  auto f = hills(-0.5, 1.0, 0.015, 0.4);
  f.width = 1.0;
  hp::World w = world({f}, 5);
  for (int k = 0; k < 150; ++k) w.step_tick(0.01);
  const hp::Telemetry t = w.telemetry();
  int touching = 0;
  double lowest = 1.0;
  double highest = -1.0;
  for (int leg = 0; leg < hannibal::model::kNumLegs; ++leg) {
    const auto i = static_cast<std::size_t>(leg);
    const hannibal::model::Vec3 p = t.foot[i];
    const double under = w.terrain_height(p.x, p.y);
    lowest = std::min(lowest, under);
    highest = std::max(highest, under);
    if (!t.contact[i]) continue;
    ++touching;
    EXPECT_NEAR(p.z - under, hannibal::model::kHannibal.foot_radius(), 1.5e-3) << "leg " << leg;
  }
  EXPECT_GE(touching, 3);
  EXPECT_GT(highest - lowest, 3e-3) << "the feet stand at different heights";
  EXPECT_LT(std::abs(t.roll), 0.2);
  EXPECT_LT(std::abs(t.pitch), 0.2);
}

TEST(Terrain, InvalidFeaturesAreRefused) {
  auto box = feature(hs::TerrainType::box);  // no length, no height
  EXPECT_THROW(hp::Terrain({box}, 1), std::invalid_argument);
  auto gap = feature(hs::TerrainType::gap);
  gap.width = std::nan("");
  EXPECT_THROW(hp::Terrain({gap}, 1), std::invalid_argument);
  auto slope = feature(hs::TerrainType::slope);
  slope.length = 1.0;
  slope.angle_deg = 80.0;
  EXPECT_THROW(hp::Terrain({slope}, 1), std::invalid_argument);
  EXPECT_THROW(world({box}), std::invalid_argument);
  auto flat = hills(0.5, 1.0, 0.0, 0.5);
  EXPECT_THROW(hp::Terrain({flat}, 1), std::invalid_argument);
  auto endless = hills(0.5, 1.0, 0.01, std::numeric_limits<double>::infinity());
  EXPECT_THROW(hp::Terrain({endless}, 1), std::invalid_argument);
}
