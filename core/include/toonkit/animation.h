// toonkit/animation.h: scenes that move. A glTF file's node hierarchy, its
// animations, skins and morph targets, kept beside the flattened Scene that
// the rasterizer reads, and the posing that rewrites that Scene for a time.
//
// A Scene's instances, cameras and lights are placed by nodes; a node's local
// transform is its rest translation, rotation and scale with an animation's
// channels sampled over them (glTF 2.0, 3.11). Posing evaluates every node's
// world transform, parents first, then moves what hangs from them: instance
// transforms, camera frames, light positions and directions, and the
// vertices and normals of meshes that a skin or morph targets deform. Meshes
// that nothing deforms are not touched, so their content (and every cache
// keyed on it: line topology, shadow structure) stays as it was.
//
// Time is in seconds on the file's timeline; frame N of a shot is at
// N / fps seconds (frame_seconds), which is how Blender 3.4's exporter writes
// it (reference/animation/README.md). Blender writes one glTF animation per
// action (an armature's, a shape key's, a light's), so a shot plays all of a
// file's animations together unless one is chosen.
#pragma once

#include "toonkit/math.h"

#include <glm/gtc/quaternion.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace toonkit {

struct Scene;

enum class Interpolation { Step, Linear, CubicSpline };
enum class AnimatedPath { Translation, Rotation, Scale, Weights };
const char* to_string(Interpolation interpolation);
const char* to_string(AnimatedPath path);

// One animated property of one node: glTF's channel with its sampler.
struct AnimationChannel {
    uint32_t node = 0;  // index into SceneRig::nodes
    AnimatedPath path = AnimatedPath::Translation;
    Interpolation interpolation = Interpolation::Linear;
    std::vector<double> times;   // seconds, finite, strictly increasing
    // Per key, `width` values (three groups of them for CubicSpline: in
    // tangent, value, out tangent); rotations as x, y, z, w.
    std::vector<double> values;
    uint32_t width = 0;  // 3 translation and scale, 4 rotation, the morph target count for weights
    std::string place;   // "animations[0] 'Orbit' channels[2]", for messages

    // The channel's value at `seconds` (width values): the first key's
    // before the first key, the last one's after the last.
    void sample(double seconds, double* out) const;
};

struct Animation {
    std::string name;  // "animation <i>" when the file gives none
    std::vector<AnimationChannel> channels;
    double start = 0.0, end = 0.0;  // seconds: the earliest and latest key of any channel
};

struct SceneNode {
    std::string name;
    int parent = -1;  // index into SceneRig::nodes; a parent comes before its children
    DVec3 translation{0.0};
    glm::dquat rotation{1.0, 0.0, 0.0, 0.0};  // w, x, y, z
    DVec3 scale{1.0};
    // A node given by a matrix is not animatable (glTF 2.0, 3.11).
    std::optional<DMat4> matrix;
    std::vector<double> weights;  // morph target weights: the node's, or its mesh's default
};

struct Skin {
    std::string name;
    std::vector<uint32_t> joints;     // indices into SceneRig::nodes
    std::vector<DMat4> inverse_bind;  // one per joint
};

// The rest data of a mesh that moves by itself: morph targets and/or a skin.
// Posing rewrites Scene::meshes[mesh] from it: the positions morphed and
// skinned, then the normals worked out again from the posed triangles, as
// Blender does (skinning the file's normals instead, as glTF viewers do,
// leaves them up to 20 degrees from Blender's on a bending limb;
// reference/animation/README.md). Triangles keep their indices.
struct MeshDeformer {
    uint32_t mesh = 0;      // index into Scene::meshes
    uint32_t instance = 0;  // index into Scene::instances: the one instance drawing that mesh
    uint32_t node = 0;      // the node whose weights (and skin) drive it
    int skin = -1;          // index into SceneRig::skins, or none
    std::vector<Vec3> rest_positions;
    std::vector<std::vector<Vec3>> target_positions;  // per morph target, a displacement per vertex
    // Per vertex, up to eight influences (JOINTS_0/WEIGHTS_0 and _1); a
    // weight of 0 is no influence. Joints index Skin::joints.
    std::vector<std::array<uint16_t, 8>> joints;
    std::vector<std::array<float, 8>> weights;
};

// What a Scene keeps of its file to pose it again at another time.
struct SceneRig {
    std::vector<SceneNode> nodes;
    std::vector<Animation> animations;
    std::vector<Skin> skins;
    std::vector<MeshDeformer> deformers;
    // The node that places each Scene::instances / cameras / lights entry;
    // -1 for one that no node places (a default camera or light).
    std::vector<int> instance_node, camera_node, light_node;
};

inline double frame_seconds(double frame, double fps) { return frame / fps; }

// The animation `which` names: its name, or its index as a decimal number.
// Throws toonkit::Error naming the scene and listing the animations when
// none matches.
const Animation& find_animation(const Scene& scene, const std::string& which);
// What a shot plays: the animation `which` names, or every animation of the
// scene when `which` is empty.
std::vector<const Animation*> shot_animations(const Scene& scene, const std::string& which);

// Poses `scene` in place at `seconds`, each of `animations` sampled there
// (a channel of a later one wins over an earlier one's on the same node and
// property); none: the rest pose, every node as the file gives it. A scene
// without a rig (Scene::rig) is left as it is.
void pose_scene(Scene& scene, const std::vector<const Animation*>& animations, double seconds);

}  // namespace toonkit
