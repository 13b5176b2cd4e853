// Each terrain type puts its geometry where the scenario says: checked against the
// feature's own numbers, both on the Terrain description and by ray casts into Bullet.
#include <cmath>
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
}
