// animation.cpp: sampling glTF animation channels and posing a scene (see
// toonkit/animation.h).
#include "toonkit/animation.h"

#include "toonkit/error.h"
#include "toonkit/scene.h"

#include <glm/gtc/matrix_transform.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace toonkit {

const char* to_string(Interpolation interpolation) {
    switch (interpolation) {
        case Interpolation::Step: return "STEP";
        case Interpolation::Linear: return "LINEAR";
        case Interpolation::CubicSpline: return "CUBICSPLINE";
    }
    return "?";
}

const char* to_string(AnimatedPath path) {
    switch (path) {
        case AnimatedPath::Translation: return "translation";
        case AnimatedPath::Rotation: return "rotation";
        case AnimatedPath::Scale: return "scale";
        case AnimatedPath::Weights: return "weights";
    }
    return "?";
}

namespace {

// Spherical linear interpolation of unit quaternions (x, y, z, w) along the
// shorter arc, as glTF 2.0's appendix on interpolation gives it; nearly
// parallel ones are interpolated linearly (the sine's division would lose
// every digit).
void slerp(const double* a, const double* b, double u, double* out) {
    double d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    double sign = 1.0;
    if (d < 0.0) {
        d = -d;
        sign = -1.0;
    }
    double wa, wb;
    if (d > 0.9995) {
        wa = 1.0 - u;
        wb = u;
    } else {
        const double angle = std::acos(d), s = std::sin(angle);
        wa = std::sin((1.0 - u) * angle) / s;
        wb = std::sin(u * angle) / s;
    }
    double norm = 0.0;
    for (int c = 0; c < 4; ++c) {
        out[c] = wa * a[c] + sign * wb * b[c];
        norm += out[c] * out[c];
    }
    norm = std::sqrt(norm);
    for (int c = 0; c < 4; ++c) out[c] /= norm;
}

void normalize_quaternion(double* q) {
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (norm > 0.0)
        for (int c = 0; c < 4; ++c) q[c] /= norm;
}

// T * R * S (glTF 2.0, 3.5.3), or the node's matrix.
DMat4 local_matrix(const SceneNode& node, const DVec3& t, const glm::dquat& r, const DVec3& s) {
    if (node.matrix) return *node.matrix;
    DMat4 m = glm::translate(DMat4(1.0), t);
    m *= glm::mat4_cast(r);
    return glm::scale(m, s);
}

// A node's animated state while a pose is worked out.
struct NodePose {
    DVec3 translation;
    glm::dquat rotation;
    DVec3 scale;
    std::vector<double> weights;
    DMat4 world{1.0};
};

// Removes scale from the axes of a node's frame (Gram-Schmidt, right first):
// a camera frame must be orthonormal for world_to_camera() to be a rigid
// motion.
Mat4 rigid_frame(const DMat4& m) {
    const DVec3 right = glm::normalize(DVec3(m[0]));
    const DVec3 up = glm::normalize(DVec3(m[1]) - glm::dot(DVec3(m[1]), right) * right);
    const DVec3 back = glm::cross(right, up);
    return Mat4(DMat4(glm::dvec4(right, 0.0), glm::dvec4(up, 0.0), glm::dvec4(back, 0.0), m[3]));
}

void deform(const MeshDeformer& d, const NodePose& driver, const SceneRig& rig, const std::vector<NodePose>& poses,
            Mesh& mesh) {
    const size_t n = d.rest_positions.size();
    // Joint matrices: world(joint) * inverse bind. The skinned node's own
    // transform does not apply (glTF 2.0, 3.7.3.3): the joints place the mesh.
    std::vector<DMat4> joint_matrix;
    if (d.skin >= 0) {
        const Skin& skin = rig.skins[size_t(d.skin)];
        joint_matrix.resize(skin.joints.size());
        for (size_t j = 0; j < skin.joints.size(); ++j)
            joint_matrix[j] = poses[skin.joints[j]].world * skin.inverse_bind[j];
    }
    const size_t targets = d.target_positions.size();
    std::vector<double> w(targets, 0.0);
    for (size_t k = 0; k < targets && k < driver.weights.size(); ++k) w[k] = driver.weights[k];
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t v = r.begin(); v != r.end(); ++v) {
            DVec3 p(d.rest_positions[v]);
            for (size_t k = 0; k < targets; ++k)
                if (w[k] != 0.0) p += w[k] * DVec3(d.target_positions[k][v]);
            if (d.skin >= 0) {
                DMat4 m(0.0);
                double total = 0.0;
                for (int i = 0; i < 8; ++i) {
                    const float weight = d.weights[v][i];
                    if (weight == 0.0f) continue;
                    m += double(weight) * joint_matrix[d.joints[v][i]];
                    total += double(weight);
                }
                // Weights that do not sum to one (rounding in the file) are
                // taken relative to their sum; a vertex with none stays put.
                if (total > 0.0) p = DVec3((m / total) * glm::dvec4(p, 1.0));
            }
            mesh.positions[v] = Vec3(p);
        }
    });
    mesh.normals = angle_weighted_normals(mesh.positions, mesh.indices);
}

}  // namespace

void AnimationChannel::sample(double seconds, double* out) const {
    const size_t keys = times.size();
    const size_t group = interpolation == Interpolation::CubicSpline ? 3 * size_t(width) : size_t(width);
    // The value of key k (for CubicSpline, the middle of its three groups).
    const auto value = [&](size_t k) {
        return values.data() + k * group + (interpolation == Interpolation::CubicSpline ? width : 0);
    };
    const auto copy = [&](const double* v) {
        std::copy(v, v + width, out);
        if (path == AnimatedPath::Rotation) normalize_quaternion(out);
    };
    if (keys == 0) return;
    if (!(seconds > times.front())) return copy(value(0));
    if (!(seconds < times.back())) return copy(value(keys - 1));
    const size_t k = size_t(std::upper_bound(times.begin(), times.end(), seconds) - times.begin()) - 1;
    const double t0 = times[k], t1 = times[k + 1], dt = t1 - t0, u = (seconds - t0) / dt;
    switch (interpolation) {
        case Interpolation::Step: return copy(value(k));
        case Interpolation::Linear:
            if (path == AnimatedPath::Rotation) return slerp(value(k), value(k + 1), u, out);
            for (uint32_t c = 0; c < width; ++c) out[c] = (1.0 - u) * value(k)[c] + u * value(k + 1)[c];
            return;
        case Interpolation::CubicSpline: {
            // Hermite spline between v_k and v_k+1 with the out tangent b_k and
            // the in tangent a_k+1, both scaled by the key interval.
            const double* b = values.data() + k * group + 2 * size_t(width);
            const double* a = values.data() + (k + 1) * group;
            const double u2 = u * u, u3 = u2 * u;
            const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
            for (uint32_t c = 0; c < width; ++c)
                out[c] = h00 * value(k)[c] + h10 * dt * b[c] + h01 * value(k + 1)[c] + h11 * dt * a[c];
            if (path == AnimatedPath::Rotation) normalize_quaternion(out);
            return;
        }
    }
}

std::vector<const Animation*> shot_animations(const Scene& scene, const std::string& which) {
    if (!which.empty()) return {&find_animation(scene, which)};
    std::vector<const Animation*> all;
    if (scene.rig)
        for (const Animation& a : scene.rig->animations) all.push_back(&a);
    return all;
}

const Animation& find_animation(const Scene& scene, const std::string& which) {
    const std::vector<Animation> none;
    const std::vector<Animation>& animations = scene.rig ? scene.rig->animations : none;
    for (const Animation& a : animations)
        if (a.name == which) return a;
    if (!which.empty() && std::all_of(which.begin(), which.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        const size_t index = which.size() < 10 ? std::stoul(which) : animations.size();
        if (index < animations.size()) return animations[index];
    }
    std::string names;
    for (size_t i = 0; i < animations.size(); ++i)
        names += (i ? ", " : "") + std::to_string(i) + " '" + animations[i].name + "'";
    throw Error(located(scene.source, "animation", "no animation '" + which + "' (" +
                                                     (names.empty() ? "the scene has none" : "animations: " + names) +
                                                     ")"));
}

void pose_scene(Scene& scene, const std::vector<const Animation*>& animations, double seconds) {
    if (!scene.rig) return;
    const SceneRig& rig = *scene.rig;
    std::vector<NodePose> poses(rig.nodes.size());
    for (size_t i = 0; i < rig.nodes.size(); ++i) {
        const SceneNode& node = rig.nodes[i];
        poses[i].translation = node.translation;
        poses[i].rotation = node.rotation;
        poses[i].scale = node.scale;
        poses[i].weights = node.weights;
    }
    for (const Animation* animation : animations) {
        double v[4];
        for (const AnimationChannel& channel : animation->channels) {
            NodePose& pose = poses[channel.node];
            switch (channel.path) {
                case AnimatedPath::Translation:
                    channel.sample(seconds, v);
                    pose.translation = DVec3(v[0], v[1], v[2]);
                    break;
                case AnimatedPath::Rotation:
                    channel.sample(seconds, v);
                    pose.rotation = glm::dquat(v[3], v[0], v[1], v[2]);
                    break;
                case AnimatedPath::Scale:
                    channel.sample(seconds, v);
                    pose.scale = DVec3(v[0], v[1], v[2]);
                    break;
                case AnimatedPath::Weights:
                    pose.weights.assign(channel.width, 0.0);
                    channel.sample(seconds, pose.weights.data());
                    break;
            }
        }
    }
    for (size_t i = 0; i < rig.nodes.size(); ++i) {
        const SceneNode& node = rig.nodes[i];
        const DMat4 local = local_matrix(node, poses[i].translation, poses[i].rotation, poses[i].scale);
        poses[i].world = node.parent >= 0 ? poses[size_t(node.parent)].world * local : local;
    }
    for (size_t i = 0; i < scene.instances.size() && i < rig.instance_node.size(); ++i)
        if (rig.instance_node[i] >= 0) scene.instances[i].object_to_world = Mat4(poses[size_t(rig.instance_node[i])].world);
    for (size_t i = 0; i < scene.cameras.size() && i < rig.camera_node.size(); ++i)
        if (rig.camera_node[i] >= 0) scene.cameras[i].camera_to_world = rigid_frame(poses[size_t(rig.camera_node[i])].world);
    for (size_t i = 0; i < scene.lights.size() && i < rig.light_node.size(); ++i) {
        if (rig.light_node[i] < 0) continue;
        const DMat4& world = poses[size_t(rig.light_node[i])].world;
        scene.lights[i].position = Vec3(world[3]);
        scene.lights[i].direction = Vec3(glm::normalize(DVec3(world * glm::dvec4(0.0, 0.0, -1.0, 0.0))));
    }
    for (const MeshDeformer& d : rig.deformers) {
        deform(d, poses[d.node], rig, poses, scene.meshes[d.mesh]);
        // A skinned mesh is placed by its joints alone.
        if (d.skin >= 0) scene.instances[d.instance].object_to_world = Mat4(1.0f);
    }
}

}  // namespace toonkit
