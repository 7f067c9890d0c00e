// test_shot_reuse.cpp: what a shot does not redo from frame to frame. The
// bending tube (reference/animation/, a skinned and morphed mesh) keeps one
// line topology for all its poses, and its lines are the ones a fresh build
// gives; the motion poses are handed on to the next frame.
#include "toonkit/animation.h"
#include "toonkit/loaders.h"
#include "toonkit/object_lines.h"
#include "toonkit/registry.h"
#include "toonkit/sequence.h"
#include "toonkit/style.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

using namespace toonkit;

namespace {

const std::string kTube = std::string(TOONKIT_SOURCE_DIR) + "/reference/animation/bending_tube/scene.gltf";

Style tube_style(Registry& registry) {
    return Style::load(std::string(TOONKIT_SOURCE_DIR) + "/reference/animation/bending_tube/style.json", registry);
}

RenderOptions small() {
    RenderOptions options;
    options.width = 160;
    options.height = 120;
    return options;
}

int64_t counter(const Frame& frame, const std::string& name) { return frame.stats.counter(name); }

}  // namespace

TEST(ShotReuse, test01_a_deforming_mesh_keeps_its_line_topology_and_its_lines_are_a_fresh_builds) {
    Registry& registry = Registry::global();
    const Style style = tube_style(registry);
    const Scene scene = load_scene(kTube);
    clear_object_line_cache();
    Shot shot(scene, shot_animations(scene, ""), 24.0, small());
    const Frame first = shot.render(1, style, registry);
    EXPECT_EQ(counter(first, "silhouette topology built"), 1);
    Frame later;
    for (int n = 2; n <= 24; ++n) later = shot.render(n, style, registry);
    // Frame 24 is the furthest bend: every kind found the rest topology.
    EXPECT_EQ(counter(later, "silhouette topology built"), 0);
    EXPECT_EQ(counter(later, "silhouette topology reused"), 1);
    EXPECT_EQ(counter(later, "crease topology reused"), 1);
    EXPECT_EQ(object_line_cache_stats().builds, 1u);

    // The same frame with the cache emptied: built from the posed mesh.
    clear_object_line_cache();
    Scene posed = scene;
    pose_scene(posed, shot_animations(scene, ""), frame_seconds(24, 24.0));
    const Frame fresh = render(posed, style, small(), registry);
    ASSERT_EQ(fresh.lines.size(), later.lines.size());
    for (size_t i = 0; i < fresh.lines.size(); ++i) EXPECT_EQ(fresh.lines[i].points, later.lines[i].points) << i;
    EXPECT_EQ(0, std::memcmp(fresh.image.data(), later.image.data(), size_t(160 * 120 * 4) * sizeof(float)));
}

TEST(ShotReuse, test02_posing_is_timed_and_motion_poses_carry_over) {
    Registry& registry = Registry::global();
    const Style style = tube_style(registry);
    const Scene scene = load_scene(kTube);
    RenderOptions options = small();
    options.extra_groups = {"motion"};
    Shot shot(scene, shot_animations(scene, ""), 24.0, options);
    const Frame frame = shot.render(12, style, registry);
    ASSERT_FALSE(frame.stats.stage_ms.empty());
    EXPECT_EQ(frame.stats.stage_ms.front().first, "pose");
    EXPECT_GT(frame.stats.stage_ms.front().second, 0.0);
    // A frame of the tube's bend moves: the motion is not 0 on the tube.
    const Plane& z = frame.aovs.plane("motion.Z");
    float largest = 0.0f;
    for (size_t i = 0; i < z.size(); ++i) largest = std::max(largest, std::abs(z.data()[i]));
    EXPECT_GT(largest, 1.0f);
}
