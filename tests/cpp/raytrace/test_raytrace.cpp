// The ray-query structure (toonkit/raytrace.h): every triangle on a segment,
// once, in order, with its instance; occlusion; the kept structure.
#include "toonkit/loaders.h"
#include "toonkit/raytrace.h"

#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

using namespace toonkit;

namespace {

// Planes (2 x 2, facing +Z) at z = 0, -1, -2, ...
Scene planes(int count) {
    Scene scene;
    scene.meshes.push_back(make_plane_mesh(2.0f, 1));
    scene.materials.push_back(Material{});
    for (int k = 0; k < count; ++k) {
        Instance i;
        i.mesh = 0;
        i.object_id = uint32_t(k + 1);
        i.object_to_world = glm::translate(Mat4(1.0f), Vec3(0.0f, 0.0f, -float(k)));
        scene.instances.push_back(i);
    }
    return scene;
}

}  // namespace

TEST(Raytrace, test01_hits_lists_every_triangle_on_the_segment_once_in_order) {
    const Scene scene = planes(3);
    const auto rays = build_ray_scene(scene);
    std::vector<RayHit> hits;
    // Down from z = 5 at (0.3, 0.5), off the planes' diagonals (y = -x).
    rays->hits(Vec3(0.3f, 0.5f, 5.0f), Vec3(0.0f, 0.0f, -1.0f), 0.0f, 100.0f, hits);
    ASSERT_EQ(hits.size(), 3u);
    for (uint32_t k = 0; k < 3; ++k) {
        EXPECT_FLOAT_EQ(hits[k].t, 5.0f + float(k));
        EXPECT_EQ(hits[k].instance, k);
        EXPECT_LT(hits[k].triangle, 2u);
    }
    // The segment ends: t_far before the third plane, t_near past the first;
    // dir need not be unit (t in its lengths).
    rays->hits(Vec3(0.3f, 0.5f, 5.0f), Vec3(0.0f, 0.0f, -2.0f), 2.75f, 3.25f, hits);
    ASSERT_EQ(hits.size(), 1u);
    EXPECT_EQ(hits[0].instance, 1u);
    EXPECT_FLOAT_EQ(hits[0].t, 3.0f);
    // Beside the planes: nothing.
    rays->hits(Vec3(3.0f, 0.0f, 5.0f), Vec3(0.0f, 0.0f, -1.0f), 0.0f, 100.0f, hits);
    EXPECT_TRUE(hits.empty());
    EXPECT_TRUE(rays->occluded(Vec3(0.3f, 0.5f, 5.0f), Vec3(0.0f, 0.0f, -1.0f), 5.5f));
    EXPECT_FALSE(rays->occluded(Vec3(0.3f, 0.5f, 5.0f), Vec3(0.0f, 0.0f, -1.0f), 4.5f));
    EXPECT_NEAR(rays->diagonal(), std::sqrt(2.0f * 2.0f + 2.0f * 2.0f + 2.0f * 2.0f), 1e-5f);
}

TEST(Raytrace, test02_the_cache_reuses_the_same_triangles_and_rebuilds_others) {
    RaySceneCache::global().clear();
    Scene scene = planes(2);
    RaySceneCache::Outcome outcome;
    RayPartCounts counts;
    const auto first = RaySceneCache::global().get(scene, outcome, counts);
    EXPECT_EQ(outcome, RaySceneCache::Outcome::Built);
    EXPECT_EQ(RaySceneCache::global().get(scene, outcome, counts), first);
    EXPECT_EQ(outcome, RaySceneCache::Outcome::Reused);
    // A still (no rig) is one-level: moved, it is built again, and traced where it is now.
    scene.instances[1].object_to_world = glm::translate(Mat4(1.0f), Vec3(0.0f, 0.0f, -4.0f));
    const auto moved = RaySceneCache::global().get(scene, outcome, counts);
    EXPECT_EQ(outcome, RaySceneCache::Outcome::Built);
    EXPECT_FALSE(moved->two_level());
    std::vector<RayHit> hits;
    moved->hits(Vec3(0.3f, 0.5f, 5.0f), Vec3(0.0f, 0.0f, -1.0f), 0.0f, 100.0f, hits);
    ASSERT_EQ(hits.size(), 2u);
    EXPECT_FLOAT_EQ(hits[1].t, 9.0f);
    RaySceneCache::global().clear();
}
