// test_animation.cpp: glTF animations, skins and morph targets (toonkit/animation.h),
// on small files built here: sampled values against hand-computed ones, at the
// keys and between them, before the first and after the last, and the errors a
// broken animation gives.
#include "toonkit/animation.h"
#include "toonkit/loaders.h"
#include "toonkit/scene.h"

#include "tests/cpp/support/gltf_builder.h"
#include "tests/cpp/support/test_util.h"

#include <glm/gtc/constants.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>

using namespace toonkit;
using toonkit::test_support::error_of;
using toonkit::test_support::GltfBuilder;

namespace {

constexpr float kTol = 1e-5f;

#define EXPECT_VEC3_NEAR(a, b)                     \
    do {                                           \
        const Vec3 va = (a), vb = (b);             \
        EXPECT_NEAR(va.x, vb.x, kTol) << #a;       \
        EXPECT_NEAR(va.y, vb.y, kTol) << #a;       \
        EXPECT_NEAR(va.z, vb.z, kTol) << #a;       \
    } while (0)

Vec3 origin_of(const Instance& instance) { return Vec3(instance.object_to_world[3]); }

Scene posed(const Scene& rest, const std::string& which, double seconds) {
    Scene s = rest;
    pose_scene(s, {&find_animation(s, which)}, seconds);
    return s;
}

}  // namespace

TEST(Animation, test01_linear_translation_between_keys_and_clamped_outside_them) {
    GltfBuilder g;
    const int mesh = g.triangle_mesh();
    const int node = g.node({{"name", "Mover"}, {"mesh", mesh}, {"translation", {5, 0, 0}}});
    g.animation("Slide", {g.channel(node, "translation", {1.0f, 2.0f}, {0, 0, 0, 4, 2, 0}, "VEC3")});
    const Scene rest = load_gltf(g.write("linear.gltf"));
    ASSERT_TRUE(rest.rig);
    ASSERT_EQ(rest.rig->animations.size(), 1u);
    EXPECT_EQ(rest.rig->animations[0].start, 1.0);
    EXPECT_EQ(rest.rig->animations[0].end, 2.0);
    // The still is the rest pose: the node's own translation, not the animation's.
    EXPECT_VEC3_NEAR(origin_of(rest.instances[0]), Vec3(5, 0, 0));
    EXPECT_VEC3_NEAR(origin_of(posed(rest, "Slide", 1.25).instances[0]), Vec3(1, 0.5f, 0));
    EXPECT_VEC3_NEAR(origin_of(posed(rest, "Slide", 2.0).instances[0]), Vec3(4, 2, 0));   // on the last key
    EXPECT_VEC3_NEAR(origin_of(posed(rest, "Slide", 0.0).instances[0]), Vec3(0, 0, 0));   // before the first
    EXPECT_VEC3_NEAR(origin_of(posed(rest, "Slide", 9.0).instances[0]), Vec3(4, 2, 0));   // after the last
    EXPECT_VEC3_NEAR(origin_of(posed(rest, "0", 1.5).instances[0]), Vec3(2, 1, 0));       // by index
}

TEST(Animation, test02_step_holds_each_key_until_the_next) {
    GltfBuilder g;
    const int node = g.node({{"mesh", g.triangle_mesh()}});
    g.animation("Jump", {g.channel(node, "translation", {0.0f, 1.0f, 2.0f}, {0, 0, 0, 1, 0, 0, 2, 0, 0}, "VEC3", "STEP")});
    const Scene rest = load_gltf(g.write("step.gltf"));
    EXPECT_EQ(origin_of(posed(rest, "Jump", 0.999).instances[0]).x, 0.0f);
    EXPECT_EQ(origin_of(posed(rest, "Jump", 1.0).instances[0]).x, 1.0f);  // exactly on a key: that key
    EXPECT_EQ(origin_of(posed(rest, "Jump", 1.5).instances[0]).x, 1.0f);
    EXPECT_EQ(origin_of(posed(rest, "Jump", 2.5).instances[0]).x, 2.0f);
}

TEST(Animation, test03_cubic_spline_is_the_hermite_curve_with_tangents_scaled_by_the_interval) {
    GltfBuilder g;
    const int node = g.node({{"mesh", g.triangle_mesh()}});
    // Two keys 2 s apart: x from 0 to 1, out tangent of key 0 is 1 per s, in
    // tangent of key 1 is 0. Per key: in tangent, value, out tangent.
    g.animation("Ease", {g.channel(node, "translation", {0.0f, 2.0f},
                                   {0, 0, 0, /**/ 0, 0, 0, /**/ 1, 0, 0, /**/ 0, 0, 0, /**/ 1, 0, 0, /**/ 0, 0, 0},
                                   "VEC3", "CUBICSPLINE")});
    const Scene rest = load_gltf(g.write("cubic.gltf"));
    // u = 0.5: h00 = 0.5, h10 = 0.125, h01 = 0.5, h11 = -0.125; dt = 2:
    // 0.5 * 0 + 0.125 * 2 * 1 + 0.5 * 1 + (-0.125) * 2 * 0 = 0.75.
    EXPECT_NEAR(origin_of(posed(rest, "Ease", 1.0).instances[0]).x, 0.75f, kTol);
    // u = 0.25: h10 = 0.140625, h01 = 0.15625: 0.28125 + 0.15625 = 0.4375.
    EXPECT_NEAR(origin_of(posed(rest, "Ease", 0.5).instances[0]).x, 0.4375f, kTol);
    EXPECT_NEAR(origin_of(posed(rest, "Ease", 2.0).instances[0]).x, 1.0f, kTol);
}

TEST(Animation, test04_rotation_slerps_and_a_parent_carries_its_children) {
    GltfBuilder g;
    const int child = g.node({{"name", "Arm"}, {"mesh", g.triangle_mesh()}, {"translation", {2, 0, 0}}}, false);
    const int pivot = g.node({{"name", "Pivot"}, {"children", {child}}});
    const float h = std::sqrt(0.5f);
    // 0 to 90 degrees about +Y over one second (quaternions x, y, z, w).
    g.animation("Turn", {g.channel(pivot, "rotation", {0.0f, 1.0f}, {0, 0, 0, 1, 0, h, 0, h}, "VEC4")});
    const Scene rest = load_gltf(g.write("rotate.gltf"));
    // Rotating +X by 90 degrees about +Y gives -Z; half way, 45 degrees.
    EXPECT_VEC3_NEAR(origin_of(posed(rest, "Turn", 1.0).instances[0]), Vec3(0, 0, -2));
    const float c = 2.0f * std::cos(glm::quarter_pi<float>());
    EXPECT_VEC3_NEAR(origin_of(posed(rest, "Turn", 0.5).instances[0]), Vec3(c, 0, -c));
    // Slerp keeps the radius (a linear blend of the quaternions would not, unnormalized).
    EXPECT_NEAR(glm::length(origin_of(posed(rest, "Turn", 0.3).instances[0])), 2.0f, kTol);
}

TEST(Animation, test05_cameras_and_lights_follow_their_nodes) {
    GltfBuilder g;
    g.j["cameras"] = {{{"type", "perspective"}, {"perspective", {{"yfov", 0.8}, {"znear", 0.1}}}}};
    g.j["extensionsUsed"] = {"KHR_lights_punctual"};
    g.j["extensions"]["KHR_lights_punctual"]["lights"] = {{{"type", "directional"}, {"intensity", 2.0}}};
    const int camera = g.node({{"name", "Cam"}, {"camera", 0}, {"translation", {0, 0, 5}}}, false);
    const int rig = g.node({{"name", "Orbit"}, {"children", {camera}}});
    const int sun = g.node({{"name", "Sun"}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
    g.node({{"mesh", g.triangle_mesh()}});
    const float h = std::sqrt(0.5f);
    g.animation("Shot", {g.channel(rig, "rotation", {0.0f, 1.0f}, {0, 0, 0, 1, 0, h, 0, h}, "VEC4"),
                         // The sun turns from shining down -Z to shining down -X... 90 degrees about +Y.
                         g.channel(sun, "rotation", {0.0f, 1.0f}, {0, 0, 0, 1, 0, h, 0, h}, "VEC4")});
    const Scene rest = load_gltf(g.write("camera_light.gltf"));
    const Scene end = posed(rest, "Shot", 1.0);
    EXPECT_VEC3_NEAR(end.cameras[0].position(), Vec3(5, 0, 0));
    EXPECT_VEC3_NEAR(end.cameras[0].forward(), Vec3(-1, 0, 0));  // still looking at the origin
    EXPECT_VEC3_NEAR(end.lights[0].direction, Vec3(-1, 0, 0));
    EXPECT_VEC3_NEAR(rest.lights[0].direction, Vec3(0, 0, -1));
    EXPECT_FLOAT_EQ(end.lights[0].intensity, 2.0f);
}

TEST(Animation, test06_morph_target_weights_blend_positions_and_normals) {
    GltfBuilder g;
    const int dp = g.accessor({0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);  // the whole triangle up +Z by 1
    const int mesh = g.triangle_mesh({{"targets", {{{"POSITION", dp}}}}});
    g.j["meshes"][mesh]["weights"] = {0.25};
    const int node = g.node({{"name", "Blob"}, {"mesh", mesh}});
    g.animation("Bulge", {g.channel(node, "weights", {0.0f, 1.0f}, {0, 1}, "SCALAR")});
    const Scene rest = load_gltf(g.write("morph.gltf"));
    ASSERT_EQ(rest.rig->deformers.size(), 1u);
    // The rest pose is the mesh's default weights.
    EXPECT_VEC3_NEAR(rest.meshes[rest.instances[0].mesh].positions[1], Vec3(1, 0, 0.25f));
    const Scene mid = posed(rest, "Bulge", 0.5);
    EXPECT_VEC3_NEAR(mid.meshes[mid.instances[0].mesh].positions[1], Vec3(1, 0, 0.5f));
    EXPECT_VEC3_NEAR(mid.meshes[mid.instances[0].mesh].normals[1], Vec3(0, 0, 1));
    EXPECT_EQ(mid.meshes[mid.instances[0].mesh].indices, rest.meshes[rest.instances[0].mesh].indices);
}

TEST(Animation, test07_linear_blend_skinning_moves_vertices_and_normals_by_their_joints) {
    GltfBuilder g;
    // Vertex 0 on joint 0, vertex 1 on joint 1, vertex 2 half on each.
    const int joints = g.accessor_u16({0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0}, "VEC4", 3);
    const int weights = g.accessor({1, 0, 0, 0, 1, 0, 0, 0, 0.5f, 0.5f, 0, 0}, "VEC4", 3);
    const int mesh = g.triangle_mesh(nlohmann::json::object(), {{"JOINTS_0", joints}, {"WEIGHTS_0", weights}});
    const int bone1 = g.node({{"name", "Bone1"}}, false);
    const int bone0 = g.node({{"name", "Bone0"}, {"children", {bone1}}});
    const int ibm = g.accessor({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1,
                                1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}, "MAT4", 2);
    g.j["skins"] = {{{"name", "Rig"}, {"joints", {bone0, bone1}}, {"inverseBindMatrices", ibm}}};
    // The skinned node's own transform is ignored (glTF 2.0, 3.7.3.3).
    g.node({{"name", "Skinned"}, {"mesh", mesh}, {"skin", 0}, {"translation", {100, 0, 0}}});
    const float h = std::sqrt(0.5f);
    g.animation("Bend", {g.channel(bone1, "rotation", {0.0f, 1.0f}, {0, 0, 0, 1, 0, 0, h, h}, "VEC4")});
    const Scene rest = load_gltf(g.write("skin.gltf"));
    const Mesh& at_rest = rest.meshes[rest.instances[0].mesh];
    EXPECT_VEC3_NEAR(at_rest.positions[1], Vec3(1, 0, 0));
    EXPECT_EQ(rest.instances[0].object_to_world, Mat4(1.0f));
    // Bone1 turns 90 degrees about +Z: (1, 0, 0) -> (0, 1, 0); vertex 2,
    // (0, 1, 0), half still and half turned to (-1, 0, 0): (-0.5, 0.5, 0).
    const Scene bent = posed(rest, "Bend", 1.0);
    const Mesh& m = bent.meshes[bent.instances[0].mesh];
    EXPECT_VEC3_NEAR(m.positions[0], Vec3(0, 0, 0));
    EXPECT_VEC3_NEAR(m.positions[1], Vec3(0, 1, 0));
    EXPECT_VEC3_NEAR(m.positions[2], Vec3(-0.5f, 0.5f, 0));
    EXPECT_VEC3_NEAR(m.normals[1], Vec3(0, 0, 1));  // from the posed triangle, still in the XY plane
}

TEST(Animation, test11_a_shot_plays_every_animation_together_unless_one_is_named) {
    GltfBuilder g;
    const int a = g.node({{"name", "A"}, {"mesh", g.triangle_mesh()}});
    const int b = g.node({{"name", "B"}, {"mesh", g.triangle_mesh()}});
    // Blender writes one animation per action: here one moves A, one moves B.
    g.animation("ActionA", {g.channel(a, "translation", {0.0f, 1.0f}, {0, 0, 0, 2, 0, 0}, "VEC3")});
    g.animation("ActionB", {g.channel(b, "translation", {0.0f, 1.0f}, {0, 0, 0, 0, 4, 0}, "VEC3")});
    const Scene rest = load_gltf(g.write("two_actions.gltf"));
    Scene s = rest;
    pose_scene(s, shot_animations(s, ""), 0.5);
    EXPECT_VEC3_NEAR(origin_of(s.instances[0]), Vec3(1, 0, 0));
    EXPECT_VEC3_NEAR(origin_of(s.instances[1]), Vec3(0, 2, 0));
    Scene only_b = rest;
    pose_scene(only_b, shot_animations(only_b, "ActionB"), 0.5);
    EXPECT_VEC3_NEAR(origin_of(only_b.instances[0]), Vec3(0, 0, 0));
    EXPECT_VEC3_NEAR(origin_of(only_b.instances[1]), Vec3(0, 2, 0));
    EXPECT_TRUE(shot_animations(make_teapot_scene(4), "").empty());
}

TEST(Animation, test08_broken_animations_name_the_animation_and_the_channel) {
    const auto build = [](const std::function<void(GltfBuilder&, int)>& edit) {
        GltfBuilder g;
        const int node = g.node({{"name", "Box"}, {"mesh", g.triangle_mesh()}});
        edit(g, node);
        return g;
    };
    {
        GltfBuilder g = build([](GltfBuilder& g, int node) {
            g.animation("Walk", {g.channel(node, "translation", {0.0f, 1.0f, 1.0f}, std::vector<float>(9, 0.0f), "VEC3")});
        });
        const std::string path = g.write("times.gltf");
        EXPECT_EQ(error_of([&] { load_gltf(path); }),
                  path + ": animations[0] 'Walk' channels[0] (translation of node 'Box') input: key times not "
                         "increasing: key 2 at 1.000000 s after 1.000000 s");
    }
    {
        GltfBuilder g = build([](GltfBuilder& g, int node) {
            g.animation("Walk", {g.channel(node, "translation", {0.0f, 1.0f}, std::vector<float>(9, 0.0f), "VEC3")});
        });
        const std::string path = g.write("count.gltf");
        EXPECT_EQ(error_of([&] { load_gltf(path); }),
                  path + ": animations[0] 'Walk' channels[0] (translation of node 'Box') output: 3 elements for 2 "
                         "keys (LINEAR needs 2)");
    }
    {
        GltfBuilder g = build([](GltfBuilder& g, int node) {
            g.animation("Walk", {g.channel(node, "scale", {0.0f, 1.0f}, {1, 1, 1, 1, NAN, 1}, "VEC3")});
        });
        const std::string path = g.write("nan.gltf");
        EXPECT_EQ(error_of([&] { load_gltf(path); }),
                  path + ": animations[0] 'Walk' channels[0] (scale of node 'Box') output: element 1 is not a "
                         "finite number");
    }
    {
        GltfBuilder g = build([](GltfBuilder& g, int node) {
            g.animation("Walk", {g.channel(node, "weights", {0.0f}, {1}, "SCALAR")});
        });
        const std::string path = g.write("weights.gltf");
        EXPECT_EQ(error_of([&] { load_gltf(path); }),
                  path + ": animations[0] 'Walk' channels[0] (weights of node 'Box'): the node's mesh has no morph "
                         "targets");
    }
    {
        GltfBuilder g;
        const int joints = g.accessor_u16({0, 0, 0, 0, 3, 0, 0, 0, 0, 0, 0, 0}, "VEC4", 3);
        const int weights = g.accessor({1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, "VEC4", 3);
        const int mesh = g.triangle_mesh(nlohmann::json::object(), {{"JOINTS_0", joints}, {"WEIGHTS_0", weights}});
        const int bone = g.node({{"name", "Bone"}});
        g.j["skins"] = {{{"name", "Rig"}, {"joints", {bone}}}};
        g.node({{"mesh", mesh}, {"skin", 0}});
        const std::string path = g.write("joint.gltf");
        EXPECT_EQ(error_of([&] { load_gltf(path); }),
                  path + ": meshes[0].primitives[0].attributes.JOINTS_0: vertex 1: joint 3 out of range (skin 'Rig' "
                         "has 1 joints)");
    }
}

TEST(Animation, test09_an_unknown_animation_lists_the_ones_there_are) {
    GltfBuilder g;
    const int node = g.node({{"mesh", g.triangle_mesh()}});
    g.animation("Idle", {g.channel(node, "translation", {0.0f}, {0, 0, 0}, "VEC3")});
    g.animation("", {g.channel(node, "translation", {0.0f}, {1, 0, 0}, "VEC3")});
    const std::string path = g.write("names.gltf");
    const Scene rest = load_gltf(path);
    EXPECT_EQ(find_animation(rest, "animation 1").name, "animation 1");
    EXPECT_EQ(error_of([&] { find_animation(rest, "Run"); }),
              path + ": animation: no animation 'Run' (animations: 0 'Idle', 1 'animation 1')");
    EXPECT_EQ(error_of([&] { find_animation(rest, "2"); }),
              path + ": animation: no animation '2' (animations: 0 'Idle', 1 'animation 1')");
    const Scene teapot = make_teapot_scene(4);
    EXPECT_EQ(error_of([&] { find_animation(teapot, "Idle"); }), "<teapot>: animation: no animation 'Idle' (the scene has none)");
}

TEST(Animation, test10_a_single_key_and_the_rest_pose_are_exact) {
    GltfBuilder g;
    const int node = g.node({{"mesh", g.triangle_mesh()}, {"translation", {1, 2, 3}}});
    g.animation("Hold", {g.channel(node, "translation", {0.5f}, {7, 8, 9}, "VEC3")});
    const Scene rest = load_gltf(g.write("single.gltf"));
    for (double t : {0.0, 0.5, 3.0}) EXPECT_EQ(origin_of(posed(rest, "Hold", t).instances[0]), Vec3(7, 8, 9));
    // Posing at rest again gives back the loaded scene exactly.
    Scene again = posed(rest, "Hold", 0.5);
    pose_scene(again, {}, 0.0);
    EXPECT_EQ(again.instances[0].object_to_world, rest.instances[0].object_to_world);
    EXPECT_EQ(frame_seconds(12, 24), 0.5);
}

TEST(Animation, test12_the_self_contained_fixture_poses_by_hand_computed_values) {
    // tests/data/animated.gltf (tests/data/make_fixtures.py): at t = 0.5, on a
    // key of every channel: Root moved to x = 0.5 (STEP) and scaled 1.5
    // (CUBICSPLINE), Tip turned 45 degrees about +Z (LINEAR), the Bulge weight
    // 1 (vertices 4 and 5 pushed 0.5 along +Z, a sparse target).
    const Scene rest = load_gltf(std::string(TOONKIT_SOURCE_DIR) + "/tests/data/animated.gltf");
    ASSERT_EQ(rest.rig->animations.size(), 2u);
    ASSERT_EQ(rest.rig->deformers.size(), 1u);
    Scene s = rest;
    pose_scene(s, shot_animations(s, ""), 0.5);
    const Mesh& m = s.meshes[s.instances[0].mesh];
    EXPECT_VEC3_NEAR(m.positions[0], Vec3(0.5f, 0, 0));
    // Vertex 4, (0, 2, 0) + (0, 0, 0.5), on Tip: T(0.5, 0, 0) S(1.5) T(0, 1, 0) R(45 deg) T(0, -1, 0).
    const float r = std::sqrt(0.5f);
    EXPECT_VEC3_NEAR(m.positions[4], Vec3(0.5f + 1.5f * -r, 1.5f * (1.0f + r), 0.75f));
    EXPECT_VEC3_NEAR(s.cameras[0].position(), Vec3(0.5f, 1, 5));  // not under an animated node
}
