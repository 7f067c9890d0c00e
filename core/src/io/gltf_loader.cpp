// gltf_loader.cpp: glTF 2.0 scenes (.gltf and .glb) through tinygltf: the node
// hierarchy, triangle meshes, base-colour materials and textures, cameras and
// KHR_lights_punctual lights, and what makes them move: animations, skins and
// morph targets (kept in the Scene's rig, toonkit/animation.h). Every
// accessor is checked before it is read, so a malformed file is an error
// naming the file and the mesh, accessor or animation channel, not a read
// past a buffer.
#include "toonkit/animation.h"
#include "toonkit/error.h"
#include "toonkit/loaders.h"

#include "io/file_bytes.h"
#include "io/gltf_accessors.h"

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include <algorithm>
#include <array>
#include <deque>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
#include <set>

namespace toonkit {
namespace {

using gltf::AccessorReader;
using gltf::Elements;

const char* mode_name(int mode) {
    switch (mode) {
        case TINYGLTF_MODE_POINTS: return "points";
        case TINYGLTF_MODE_LINE: return "lines";
        case TINYGLTF_MODE_LINE_LOOP: return "line loop";
        case TINYGLTF_MODE_LINE_STRIP: return "line strip";
        default: return "unknown";
    }
}

Wrap wrap_mode(int gl) {
    switch (gl) {
        case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE: return Wrap::ClampToEdge;
        case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT: return Wrap::MirroredRepeat;
        default: return Wrap::Repeat;
    }
}

class GltfReader {
public:
    GltfReader(const std::string& path, const std::string& base_dir, const tinygltf::Model& model)
        : m_path(path), m_base_dir(base_dir), m_model(model), m_accessors(path, model) {
        m_mesh_of.resize(model.meshes.size());
        m_merged_of.assign(model.meshes.size(), -1);
        for (size_t i = 0; i < model.meshes.size(); ++i) m_mesh_of[i].assign(model.meshes[i].primitives.size(), -1);
        m_material_of.assign(model.materials.size(), -1);
        m_texture_of.assign(model.textures.size(), kNotRead);
        m_decoded.resize(model.images.size());
        m_rig_node_of.assign(model.nodes.size(), -1);
        m_skin_of.assign(model.skins.size(), -1);
        for (const auto* list : {&model.extensionsUsed, &model.extensionsRequired})
            if (std::find(list->begin(), list->end(), "KHR_mesh_quantization") != list->end()) m_quantized = true;
    }

    Scene read() {
        m_scene.source = m_path;
        for (const std::string& ext : m_model.extensionsRequired)
            if (ext != "KHR_lights_punctual" && ext != "KHR_materials_unlit" && ext != "KHR_mesh_quantization")
                fail("extensionsRequired", "extension " + ext + " is required but toonkit does not support it");
        for (int root : roots()) visit(root, -1, 0);
        for (PendingDeformer& pending : m_pending) add_deformer(pending);
        for (size_t a = 0; a < m_model.animations.size(); ++a) read_animation(a);
        // Everything is placed by posing the rig at rest: the one place that
        // turns nodes into world transforms, for stills and shots alike.
        m_scene.rig = m_rig;
        m_scene.cleanup = m_cleanup;
        pose_scene(m_scene, {}, 0.0);
        if (m_scene.triangle_count() == 0)
            m_scene.warnings.push_back(located(m_path, "", std::string("nothing to draw: the scene has no ") +
                                                               (m_scene.instances.empty() ? "meshes" : "triangles") +
                                                               "; rendering the background"));
        if (m_scene.cameras.empty()) m_scene.cameras.push_back(m_scene.framing_camera());
        if (m_scene.lights.empty()) m_scene.lights.push_back(m_scene.default_light());
        return std::move(m_scene);
    }

private:
    [[noreturn]] void fail(const std::string& place, const std::string& message) const {
        throw Error(located(m_path, place, message));
    }

    std::vector<int> roots() const {
        if (!m_model.scenes.empty()) {
            const int index = m_model.defaultScene >= 0 ? m_model.defaultScene : 0;
            if (size_t(index) >= m_model.scenes.size())
                fail("scene", "scene " + std::to_string(index) + " out of range");
            return m_model.scenes[index].nodes;
        }
        // No scenes: every node that is nobody's child is a root.
        std::vector<bool> is_child(m_model.nodes.size(), false);
        for (const tinygltf::Node& node : m_model.nodes)
            for (int child : node.children)
                if (child >= 0 && size_t(child) < is_child.size()) is_child[child] = true;
        std::vector<int> out;
        for (size_t i = 0; i < is_child.size(); ++i)
            if (!is_child[i]) out.push_back(int(i));
        return out;
    }

    // The node as the rig keeps it: its rest transform and morph weights.
    SceneNode rest_node(const tinygltf::Node& node, int parent, const std::string& place) const {
        SceneNode out;
        out.name = !node.name.empty() ? node.name : place;
        out.parent = parent;
        if (node.matrix.size() == 16) out.matrix = glm::make_mat4(node.matrix.data());  // column-major, as GLM
        if (node.translation.size() == 3) out.translation = DVec3(node.translation[0], node.translation[1], node.translation[2]);
        if (node.rotation.size() == 4)
            out.rotation = glm::dquat(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
        if (node.scale.size() == 3) out.scale = DVec3(node.scale[0], node.scale[1], node.scale[2]);
        out.weights = node.weights;
        if (out.weights.empty() && node.mesh >= 0 && size_t(node.mesh) < m_model.meshes.size())
            out.weights = m_model.meshes[node.mesh].weights;
        return out;
    }

    void visit(int index, int parent, size_t depth) {
        const std::string place = "nodes[" + std::to_string(index) + "]";
        if (index < 0 || size_t(index) >= m_model.nodes.size()) fail(place, "node index out of range");
        if (depth > m_model.nodes.size()) fail(place, "the node hierarchy has a cycle");
        const tinygltf::Node& node = m_model.nodes[index];
        const int self = int(m_rig->nodes.size());
        m_rig->nodes.push_back(rest_node(node, parent, place));
        m_rig_node_of[index] = self;
        if (node.mesh >= 0) add_mesh_instances(node, place, self);
        if (node.camera >= 0) add_camera(node, place, self);
        const auto light = node.extensions.find("KHR_lights_punctual");
        if (light != node.extensions.end() && light->second.Has("light"))
            add_light(light->second.Get("light").GetNumberAsInt(), node, place, self);
        for (int child : node.children) visit(child, self, depth + 1);
    }

    void add_mesh_instances(const tinygltf::Node& node, const std::string& place, int rig_node) {
        if (size_t(node.mesh) >= m_model.meshes.size())
            fail(place, "mesh " + std::to_string(node.mesh) + " out of range (" +
                            std::to_string(m_model.meshes.size()) + " meshes)");
        if (node.skin >= 0 && size_t(node.skin) >= m_model.skins.size())
            fail(place, "skin " + std::to_string(node.skin) + " out of range (" +
                            std::to_string(m_model.skins.size()) + " skins)");
        const tinygltf::Mesh& mesh = m_model.meshes[node.mesh];
        // A mesh of several primitives that nothing deforms is one object, as
        // in the program that wrote it (an exporter writes a primitive per
        // material): one instance of one Mesh whose triangles keep their
        // primitives' materials, so where two materials meet is a material
        // boundary, not two borders, and the object has one id.
        const bool deformed_any = node.skin >= 0 || std::any_of(mesh.primitives.begin(), mesh.primitives.end(),
                                                                [](const auto& p) { return !p.targets.empty(); });
        if (mesh.primitives.size() > 1 && !deformed_any) {
            Instance instance;
            instance.name = !node.name.empty() ? node.name : mesh.name;
            instance.mesh = merged_mesh_for(node.mesh);
            instance.material = material_for(mesh.primitives[0].material);
            instance.object_id = uint32_t(m_scene.instances.size() + 1);
            m_scene.instances.push_back(instance);
            m_rig->instance_node.push_back(rig_node);
            return;
        }
        for (size_t p = 0; p < mesh.primitives.size(); ++p) {
            Instance instance;
            instance.name = !node.name.empty() ? node.name : mesh.name;
            // A mesh that moves by itself is its instance's own: posing
            // rewrites its vertices.
            const bool deformed = node.skin >= 0 || !mesh.primitives[p].targets.empty();
            if (deformed) {
                instance.mesh = uint32_t(m_scene.meshes.size());
                m_scene.meshes.push_back(build_mesh(node.mesh, int(p)));
                m_pending.push_back({node.mesh, int(p), node.skin, uint32_t(rig_node),
                                     uint32_t(m_scene.instances.size()), instance.mesh});
            } else {
                instance.mesh = mesh_for(node.mesh, int(p));
            }
            instance.material = material_for(mesh.primitives[p].material);
            instance.object_id = uint32_t(m_scene.instances.size() + 1);
            m_scene.instances.push_back(instance);
            m_rig->instance_node.push_back(rig_node);
        }
    }

    void add_camera(const tinygltf::Node& node, const std::string& place, int rig_node) {
        if (size_t(node.camera) >= m_model.cameras.size())
            fail(place, "camera " + std::to_string(node.camera) + " out of range");
        const tinygltf::Camera& source = m_model.cameras[node.camera];
        const std::string camera_place = "cameras[" + std::to_string(node.camera) + "]";
        Camera camera;
        camera.name = !source.name.empty() ? source.name : node.name;
        camera.node_name = node.name;
        if (source.type == "perspective") {
            camera.type = Camera::Type::Perspective;
            camera.yfov = float(source.perspective.yfov);
            if (source.perspective.aspectRatio > 0.0) camera.aspect = float(source.perspective.aspectRatio);
            camera.znear = float(source.perspective.znear);
            camera.zfar = float(source.perspective.zfar);
            if (!(camera.yfov > 0.0f && camera.yfov < 3.14159f))
                fail(camera_place, "yfov " + std::to_string(camera.yfov) + " is not in (0, pi)");
        } else if (source.type == "orthographic") {
            camera.type = Camera::Type::Orthographic;
            camera.ymag = float(std::abs(source.orthographic.ymag));
            if (source.orthographic.ymag != 0.0)
                camera.aspect = float(std::abs(source.orthographic.xmag / source.orthographic.ymag));
            camera.znear = float(source.orthographic.znear);
            camera.zfar = float(source.orthographic.zfar);
            if (!(camera.ymag > 0.0f)) fail(camera_place, "ymag must not be zero");
        } else {
            fail(camera_place, "unknown camera type '" + source.type + "'");
        }
        if (!(camera.znear > 0.0f)) camera.znear = 1e-3f;  // orthographic cameras may have znear 0
        if (camera.zfar != 0.0f && !(camera.zfar > camera.znear))
            fail(camera_place, "zfar must be greater than znear");
        m_scene.cameras.push_back(camera);
        m_rig->camera_node.push_back(rig_node);
    }

    void add_light(int index, const tinygltf::Node& node, const std::string& place, int rig_node) {
        if (index < 0 || size_t(index) >= m_model.lights.size())
            fail(place, "KHR_lights_punctual light " + std::to_string(index) + " out of range (" +
                            std::to_string(m_model.lights.size()) + " lights)");
        const tinygltf::Light& source = m_model.lights[index];
        Light light;
        light.name = !source.name.empty() ? source.name : node.name;
        if (source.color.size() == 3)
            light.color = Vec3(float(source.color[0]), float(source.color[1]), float(source.color[2]));
        light.intensity = float(source.intensity);
        if (source.type == "directional") {
            light.type = Light::Type::Directional;
        } else if (source.type == "point" || source.type == "spot") {
            // A spot light is drawn as a point light: the toon models use only
            // the direction to the light. Its cone is not drawn, so say so.
            light.type = Light::Type::Point;
            if (source.type == "spot")
                m_scene.warnings.push_back(located(
                    m_path, "KHR_lights_punctual.lights[" + std::to_string(index) + "] '" + light.name + "'",
                    "a spot light is lit as a point light: its cone (outer angle " +
                        std::to_string(int(std::lround(source.spot.outerConeAngle * 180.0 / M_PI))) +
                        " degrees) is not drawn"));
        } else {
            fail("KHR_lights_punctual.lights[" + std::to_string(index) + "]",
                 "unknown light type '" + source.type + "'");
        }
        m_scene.lights.push_back(light);
        m_rig->light_node.push_back(rig_node);
    }

    // Every element of a VEC3 accessor (POSITION, NORMAL), appended to
    // `out`. Floats by one 12-byte copy each, with no per-component type
    // switch (that switch would be most of a large mesh's load); quantized
    // ones (KHR_mesh_quantization) through AccessorReader::component().
    static void append_vec3s(const Elements& e, MeshVector<Vec3>& out) {
        reserve_prefaulted(out, out.size() + e.count);
        if (e.component_type != TINYGLTF_COMPONENT_TYPE_FLOAT) {
            for (size_t i = 0; i < e.count; ++i)
                out.emplace_back(AccessorReader::component(e, i, 0), AccessorReader::component(e, i, 1),
                                 AccessorReader::component(e, i, 2));
            return;
        }
        for (size_t i = 0; i < e.count; ++i) {
            float xyz[3];
            std::memcpy(xyz, e.data + i * e.stride, sizeof xyz);
            out.emplace_back(xyz[0], xyz[1], xyz[2]);
        }
    }

    // Every index of an index accessor, appended to `out`, each below `vertices`.
    template <typename Index>
    void append_indices(const Elements& e, size_t vertices, const std::string& place,
                        MeshVector<uint32_t>& out) const {
        for (size_t i = 0; i < e.count; ++i) {
            Index index;
            std::memcpy(&index, e.data + i * e.stride, sizeof index);
            if (index >= vertices)
                fail(place, "index " + std::to_string(index) + " out of range (" + std::to_string(vertices) +
                                " vertices)");
            out.push_back(uint32_t(index));
        }
    }

    uint32_t mesh_for(int mesh_index, int primitive_index) {
        int& cached = m_mesh_of[mesh_index][primitive_index];
        if (cached >= 0) return uint32_t(cached);
        cached = int(m_scene.meshes.size());
        m_scene.meshes.push_back(build_mesh(mesh_index, primitive_index));
        return uint32_t(cached);
    }

    // The primitives of mesh `mesh_index` as one Mesh (add_mesh_instances says
    // when): their vertices one after another, triangle_materials from each
    // primitive's material, texture coordinates 0 where a primitive has none.
    uint32_t merged_mesh_for(int mesh_index) {
        int& cached = m_merged_of[size_t(mesh_index)];
        if (cached >= 0) return uint32_t(cached);
        const tinygltf::Mesh& source = m_model.meshes[size_t(mesh_index)];
        std::vector<Mesh> parts;
        bool any_uvs = false;
        for (size_t p = 0; p < source.primitives.size(); ++p) {
            parts.push_back(build_mesh(mesh_index, int(p)));
            any_uvs = any_uvs || !parts.back().uvs.empty();
        }
        Mesh merged;
        merged.name = source.name.empty() ? "meshes[" + std::to_string(mesh_index) + "]" : source.name;
        for (size_t p = 0; p < parts.size(); ++p) {
            const Mesh& part = parts[p];
            const uint32_t base = uint32_t(merged.positions.size());
            merged.positions.insert(merged.positions.end(), part.positions.begin(), part.positions.end());
            merged.normals.insert(merged.normals.end(), part.normals.begin(), part.normals.end());
            if (any_uvs) {
                if (part.uvs.empty()) merged.uvs.insert(merged.uvs.end(), part.positions.size(), Vec2(0.0f));
                else merged.uvs.insert(merged.uvs.end(), part.uvs.begin(), part.uvs.end());
            }
            for (uint32_t i : part.indices) merged.indices.push_back(base + i);
            merged.triangle_materials.insert(merged.triangle_materials.end(), part.triangle_count(),
                                             material_for(source.primitives[p].material));
        }
        cached = int(m_scene.meshes.size());
        m_scene.meshes.push_back(std::move(merged));
        return uint32_t(cached);
    }

    Mesh build_mesh(int mesh_index, int primitive_index) const {
        const tinygltf::Mesh& source = m_model.meshes[mesh_index];
        const tinygltf::Primitive& primitive = source.primitives[primitive_index];
        const std::string place =
            "meshes[" + std::to_string(mesh_index) + "].primitives[" + std::to_string(primitive_index) + "]";
        if (primitive.mode != TINYGLTF_MODE_TRIANGLES && primitive.mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
            primitive.mode != TINYGLTF_MODE_TRIANGLE_FAN)
            fail(place, "mode " + std::to_string(primitive.mode) + " (" + mode_name(primitive.mode) +
                            ") is not supported: toonkit draws triangles, strips and fans");
        Mesh mesh;
        mesh.name = source.name.empty() ? place : source.name + "/" + std::to_string(primitive_index);
        const auto attribute = [&](const std::string& name) {
            const auto found = primitive.attributes.find(name);
            return found == primitive.attributes.end() ? -1 : found->second;
        };
        const int position_accessor = attribute("POSITION");
        if (position_accessor < 0) fail(place, "no POSITION attribute");
        const Elements positions =
            m_accessors.elements(position_accessor, place + ".attributes.POSITION", TINYGLTF_TYPE_VEC3,
                                 m_quantized ? AccessorReader::kQuantizedTypes : AccessorReader::kFloatType);
        const size_t n = positions.count;
        // Sized once: growing by doubling copies a 201k-vertex mesh's arrays
        // several times and faults in their pages again at each copy.
        append_vec3s(positions, mesh.positions);
        if (const int normal_accessor = attribute("NORMAL"); normal_accessor >= 0) {
            const Elements normals =
                m_accessors.elements(normal_accessor, place + ".attributes.NORMAL", TINYGLTF_TYPE_VEC3,
                                     m_quantized ? AccessorReader::kQuantizedNormalTypes : AccessorReader::kFloatType);
            if (normals.count != n)
                fail(place + ".attributes.NORMAL", std::to_string(normals.count) + " normals for " +
                                                      std::to_string(n) + " positions");
            append_vec3s(normals, mesh.normals);
        }
        // The texture coordinates the base colour texture reads (TEXCOORD_0 by default).
        int uv_set = 0;
        if (primitive.material >= 0 && size_t(primitive.material) < m_model.materials.size())
            uv_set = std::max(0, m_model.materials[primitive.material].pbrMetallicRoughness.baseColorTexture.texCoord);
        const std::string uv_name = "TEXCOORD_" + std::to_string(uv_set);
        if (const int uv_accessor = attribute(uv_name); uv_accessor >= 0) {
            const Elements uvs =
                m_accessors.elements(uv_accessor, place + ".attributes." + uv_name, TINYGLTF_TYPE_VEC2,
                                     m_quantized ? AccessorReader::kQuantizedTypes : AccessorReader::kTexcoordTypes);
            if (uvs.count != n)
                fail(place + ".attributes." + uv_name,
                     std::to_string(uvs.count) + " texture coordinates for " + std::to_string(n) + " positions");
            reserve_prefaulted(mesh.uvs, n);
            for (size_t i = 0; i < n; ++i)
                mesh.uvs.emplace_back(AccessorReader::component(uvs, i, 0), AccessorReader::component(uvs, i, 1));
        }
        MeshVector<uint32_t> order;
        if (primitive.indices >= 0) {
            const Elements indices = m_accessors.elements(primitive.indices, place + ".indices", TINYGLTF_TYPE_SCALAR,
                                              {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                               TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT});
            reserve_prefaulted(order, indices.count);
            if (indices.component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE)
                append_indices<uint8_t>(indices, n, place, order);
            else if (indices.component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT)
                append_indices<uint16_t>(indices, n, place, order);
            else
                append_indices<uint32_t>(indices, n, place, order);
        } else {
            reserve_prefaulted(order, n);
            for (size_t i = 0; i < n; ++i) order.push_back(uint32_t(i));
        }
        if (primitive.mode == TINYGLTF_MODE_TRIANGLES) {
            if (order.size() % 3 != 0)
                fail(place, std::to_string(order.size()) + " indices is not a whole number of triangles");
            mesh.indices = std::move(order);
        } else {
            for (size_t i = 0; i + 2 < order.size(); ++i) {
                // The spec's orders: a strip alternates its winding, a fan turns about vertex 0.
                if (primitive.mode == TINYGLTF_MODE_TRIANGLE_STRIP)
                    mesh.indices.insert(mesh.indices.end(),
                                        {order[i], order[i + 1 + i % 2], order[i + 2 - i % 2]});
                else
                    mesh.indices.insert(mesh.indices.end(), {order[i + 1], order[i + 2], order[0]});
            }
        }
        m_cleanup += finalize_mesh(mesh);
        return mesh;
    }

    // A deformed instance, waiting for the whole hierarchy (its skin's
    // joints may come later in it).
    struct PendingDeformer {
        int mesh, primitive, skin;
        uint32_t node, instance, scene_mesh;
    };

    int skin_for(int index) {
        if (m_skin_of[index] >= 0) return m_skin_of[index];
        const tinygltf::Skin& source = m_model.skins[index];
        const std::string place = "skins[" + std::to_string(index) + "]";
        Skin skin;
        skin.name = !source.name.empty() ? source.name : place;
        if (source.joints.empty()) fail(place, "no joints");
        for (size_t j = 0; j < source.joints.size(); ++j) {
            const int node = source.joints[j];
            if (node < 0 || size_t(node) >= m_model.nodes.size())
                fail(place, "joints[" + std::to_string(j) + "]: node " + std::to_string(node) + " out of range");
            if (m_rig_node_of[node] < 0)
                fail(place, "joints[" + std::to_string(j) + "]: node " + std::to_string(node) + " is not in the scene");
            skin.joints.push_back(uint32_t(m_rig_node_of[node]));
        }
        skin.inverse_bind.assign(skin.joints.size(), DMat4(1.0));
        if (source.inverseBindMatrices >= 0) {
            const std::string where = place + ".inverseBindMatrices";
            const std::vector<double> m = m_accessors.doubles(source.inverseBindMatrices, where, TINYGLTF_TYPE_MAT4, 16,
                                                  {TINYGLTF_COMPONENT_TYPE_FLOAT});
            if (m.size() != 16 * skin.joints.size())
                fail(where, std::to_string(m.size() / 16) + " matrices for " + std::to_string(skin.joints.size()) +
                                " joints");
            for (size_t j = 0; j < skin.joints.size(); ++j) skin.inverse_bind[j] = glm::make_mat4(m.data() + 16 * j);
        }
        m_skin_of[index] = int(m_rig->skins.size());
        m_rig->skins.push_back(std::move(skin));
        return m_skin_of[index];
    }

    void add_deformer(const PendingDeformer& pending) {
        const tinygltf::Primitive& primitive = m_model.meshes[pending.mesh].primitives[pending.primitive];
        const std::string place =
            "meshes[" + std::to_string(pending.mesh) + "].primitives[" + std::to_string(pending.primitive) + "]";
        const Mesh& mesh = m_scene.meshes[pending.scene_mesh];
        const size_t n = mesh.positions.size();
        MeshDeformer d;
        d.mesh = pending.scene_mesh;
        d.instance = pending.instance;
        d.node = pending.node;
        d.rest_positions.assign(mesh.positions.begin(), mesh.positions.end());
        const auto vec3s = [&](int accessor, const std::string& where) {
            const std::vector<double> v = m_accessors.doubles(accessor, where, TINYGLTF_TYPE_VEC3, 3, {TINYGLTF_COMPONENT_TYPE_FLOAT});
            if (v.size() != 3 * n)
                fail(where, std::to_string(v.size() / 3) + " elements for " + std::to_string(n) + " positions");
            std::vector<Vec3> out(n);
            for (size_t i = 0; i < n; ++i) out[i] = Vec3(float(v[3 * i]), float(v[3 * i + 1]), float(v[3 * i + 2]));
            return out;
        };
        for (size_t t = 0; t < primitive.targets.size(); ++t) {
            const std::string where = place + ".targets[" + std::to_string(t) + "]";
            const auto& target = primitive.targets[t];
            // NORMAL displacements are not read: posing works the normals
            // out from the posed triangles (MeshDeformer).
            const auto position = target.find("POSITION");
            d.target_positions.push_back(position != target.end() ? vec3s(position->second, where + ".POSITION")
                                                                  : std::vector<Vec3>(n, Vec3(0.0f)));
        }
        if (pending.skin >= 0) {
            d.skin = skin_for(pending.skin);
            const size_t joints = m_rig->skins[size_t(d.skin)].joints.size();
            d.joints.assign(n, {});
            d.weights.assign(n, {});
            for (int set = 0; set < 2; ++set) {
                const std::string joints_name = "JOINTS_" + std::to_string(set), weights_name = "WEIGHTS_" + std::to_string(set);
                const auto j = primitive.attributes.find(joints_name), w = primitive.attributes.find(weights_name);
                if (j == primitive.attributes.end() && w == primitive.attributes.end()) continue;
                if (j == primitive.attributes.end() || w == primitive.attributes.end())
                    fail(place, joints_name + " and " + weights_name + " come together");
                const Elements je = m_accessors.elements(j->second, place + ".attributes." + joints_name, TINYGLTF_TYPE_VEC4,
                                             {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT});
                const Elements we = m_accessors.elements(w->second, place + ".attributes." + weights_name, TINYGLTF_TYPE_VEC4,
                                             {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                              TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT});
                if (je.count != n || we.count != n)
                    fail(place + ".attributes." + joints_name, std::to_string(je.count) + " joints and " +
                                                                   std::to_string(we.count) + " weights for " +
                                                                   std::to_string(n) + " positions");
                for (size_t v = 0; v < n; ++v)
                    for (int c = 0; c < 4; ++c) {
                        const float joint = AccessorReader::component(je, v, c);
                        const float weight = AccessorReader::component(we, v, c);
                        if (!(weight >= 0.0f) || !std::isfinite(weight))
                            fail(place + ".attributes." + weights_name,
                                 "vertex " + std::to_string(v) + ": weight " + std::to_string(weight) +
                                     " is not a finite number >= 0");
                        if (weight > 0.0f && !(size_t(joint) < joints))
                            fail(place + ".attributes." + joints_name,
                                 "vertex " + std::to_string(v) + ": joint " + std::to_string(size_t(joint)) +
                                     " out of range (skin '" + m_rig->skins[size_t(d.skin)].name + "' has " +
                                     std::to_string(joints) + " joints)");
                        d.joints[v][4 * set + c] = uint16_t(weight > 0.0f ? joint : 0.0f);
                        d.weights[v][4 * set + c] = weight;
                    }
            }
        }
        m_rig->deformers.push_back(std::move(d));
    }

    void read_animation(size_t index) {
        const tinygltf::Animation& source = m_model.animations[index];
        Animation animation;
        animation.name = !source.name.empty() ? source.name : "animation " + std::to_string(index);
        const std::string prefix = "animations[" + std::to_string(index) + "] '" + animation.name + "'";
        bool any = false;
        for (size_t c = 0; c < source.channels.size(); ++c) {
            const tinygltf::AnimationChannel& ch = source.channels[c];
            std::string place = prefix + " channels[" + std::to_string(c) + "]";
            if (ch.target_node < 0 || size_t(ch.target_node) >= m_model.nodes.size())
                fail(place, "target node " + std::to_string(ch.target_node) + " out of range");
            const int rig_node = m_rig_node_of[ch.target_node];
            if (rig_node < 0) continue;  // animates a node outside the scene drawn
            const SceneNode& node = m_rig->nodes[size_t(rig_node)];
            place += " (" + ch.target_path + " of node '" + node.name + "')";
            AnimationChannel channel;
            channel.node = uint32_t(rig_node);
            channel.place = place;
            int type = TINYGLTF_TYPE_VEC3;
            std::initializer_list<int> float_only = {TINYGLTF_COMPONENT_TYPE_FLOAT};
            std::initializer_list<int> quantized = {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE,
                                                    TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_SHORT,
                                                    TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT};
            std::initializer_list<int> components = float_only;
            if (ch.target_path == "translation") {
                channel.path = AnimatedPath::Translation;
                channel.width = 3;
            } else if (ch.target_path == "rotation") {
                channel.path = AnimatedPath::Rotation;
                channel.width = 4;
                type = TINYGLTF_TYPE_VEC4;
                components = quantized;
            } else if (ch.target_path == "scale") {
                channel.path = AnimatedPath::Scale;
                channel.width = 3;
            } else if (ch.target_path == "weights") {
                channel.path = AnimatedPath::Weights;
                channel.width = uint32_t(morph_targets_of(ch.target_node));
                type = TINYGLTF_TYPE_SCALAR;
                components = quantized;
                if (channel.width == 0) fail(place, "the node's mesh has no morph targets");
            } else {
                fail(place, "target path '" + ch.target_path + "' is not translation, rotation, scale or weights");
            }
            if (node.matrix && channel.path != AnimatedPath::Weights)
                fail(place, "the node has a matrix, which cannot be animated (glTF 2.0, 3.11)");
            if (ch.sampler < 0 || size_t(ch.sampler) >= source.samplers.size())
                fail(place, "sampler " + std::to_string(ch.sampler) + " out of range (" +
                                std::to_string(source.samplers.size()) + " samplers)");
            const tinygltf::AnimationSampler& sampler = source.samplers[ch.sampler];
            if (sampler.interpolation.empty() || sampler.interpolation == "LINEAR")
                channel.interpolation = Interpolation::Linear;
            else if (sampler.interpolation == "STEP")
                channel.interpolation = Interpolation::Step;
            else if (sampler.interpolation == "CUBICSPLINE")
                channel.interpolation = Interpolation::CubicSpline;
            else
                fail(place, "interpolation '" + sampler.interpolation + "' is not LINEAR, STEP or CUBICSPLINE");
            channel.times = m_accessors.doubles(sampler.input, place + " input", TINYGLTF_TYPE_SCALAR, 1, float_only);
            if (channel.times.empty()) fail(place + " input", "no keys");
            for (size_t k = 1; k < channel.times.size(); ++k)
                if (!(channel.times[k] > channel.times[k - 1]))
                    fail(place + " input", "key times not increasing: key " + std::to_string(k) + " at " +
                                               std::to_string(channel.times[k]) + " s after " +
                                               std::to_string(channel.times[k - 1]) + " s");
            const size_t per_key = (channel.interpolation == Interpolation::CubicSpline ? 3 : 1) *
                                   (channel.path == AnimatedPath::Weights ? channel.width : 1);
            const size_t element_width = channel.path == AnimatedPath::Weights ? 1 : channel.width;
            channel.values = m_accessors.doubles(sampler.output, place + " output", type, element_width, components);
            const size_t elements_found = channel.values.size() / element_width;
            if (elements_found != channel.times.size() * per_key)
                fail(place + " output", std::to_string(elements_found) + " elements for " +
                                            std::to_string(channel.times.size()) + " keys (" +
                                            to_string(channel.interpolation) + " needs " +
                                            std::to_string(channel.times.size() * per_key) + ")");
            animation.start = any ? std::min(animation.start, channel.times.front()) : channel.times.front();
            animation.end = any ? std::max(animation.end, channel.times.back()) : channel.times.back();
            any = true;
            animation.channels.push_back(std::move(channel));
        }
        m_rig->animations.push_back(std::move(animation));
    }

    // The morph target count of a node's mesh (the same for every primitive).
    size_t morph_targets_of(int node) const {
        const int mesh = m_model.nodes[node].mesh;
        if (mesh < 0 || size_t(mesh) >= m_model.meshes.size() || m_model.meshes[mesh].primitives.empty()) return 0;
        return m_model.meshes[mesh].primitives[0].targets.size();
    }

    uint32_t material_for(int index) {
        if (index < 0) {
            // glTF's default material: white, single-sided.
            if (m_default_material < 0) {
                m_default_material = int(m_scene.materials.size());
                Material material;
                material.name = "default";
                m_scene.materials.push_back(material);
            }
            return uint32_t(m_default_material);
        }
        const std::string place = "materials[" + std::to_string(index) + "]";
        if (size_t(index) >= m_model.materials.size())
            fail(place, "material index out of range (" + std::to_string(m_model.materials.size()) + " materials)");
        if (m_material_of[index] >= 0) return uint32_t(m_material_of[index]);
        const tinygltf::Material& source = m_model.materials[index];
        Material material;
        material.name = source.name;
        const std::vector<double>& factor = source.pbrMetallicRoughness.baseColorFactor;
        if (factor.size() == 4)
            material.base_color = Vec4(float(factor[0]), float(factor[1]), float(factor[2]), float(factor[3]));
        material.double_sided = source.doubleSided;
        const int texture = source.pbrMetallicRoughness.baseColorTexture.index;
        if (texture >= 0) material.base_color_texture = texture_for(texture, place + ".pbrMetallicRoughness.baseColorTexture");
        m_material_of[index] = int(m_scene.materials.size());
        m_scene.materials.push_back(material);
        return uint32_t(m_material_of[index]);
    }

    int texture_for(int index, const std::string& place) {
        if (size_t(index) >= m_model.textures.size())
            fail(place, "texture " + std::to_string(index) + " out of range (" +
                            std::to_string(m_model.textures.size()) + " textures)");
        if (m_texture_of[index] != kNotRead) return m_texture_of[index];
        const tinygltf::Texture& source = m_model.textures[index];
        const std::string texture_place = "textures[" + std::to_string(index) + "]";
        if (source.source < 0 || size_t(source.source) >= m_model.images.size())
            fail(texture_place, "source image " + std::to_string(source.source) + " out of range");
        Texture texture;
        const tinygltf::Image& image = m_model.images[source.source];
        texture.name = !image.uri.empty() ? image.uri : "<gltf image " + std::to_string(source.source) + ">";
        texture.width = image.width;
        texture.height = image.height;
        const std::vector<float>* rgba = decoded(source.source);
        if (!rgba) return m_texture_of[index] = -1;  // drawn without it: decoded() said so
        texture.rgba = *rgba;
        if (source.sampler >= 0) {
            if (size_t(source.sampler) >= m_model.samplers.size())
                fail(texture_place, "sampler " + std::to_string(source.sampler) + " out of range");
            const tinygltf::Sampler& sampler = m_model.samplers[source.sampler];
            texture.wrap_s = wrap_mode(sampler.wrapS);
            texture.wrap_t = wrap_mode(sampler.wrapT);
            // No mipmaps are kept, so only the magnification filter matters.
            texture.filter = sampler.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST ? Filter::Nearest : Filter::Linear;
        }
        m_texture_of[index] = int(m_scene.textures.size());
        m_scene.textures.push_back(std::move(texture));
        return m_texture_of[index];
    }

    // The image as linear RGBA floats, or null when it is missing or cannot
    // be decoded: the scene is drawn without it, with a warning naming it
    // (a shot should not stop for one lost texture). Base colour textures
    // are sRGB-encoded (glTF 2.0, 3.9.2); alpha is linear.
    const std::vector<float>* decoded(int index) {
        std::optional<std::vector<float>>& cached = m_decoded[index];
        if (cached) return &*cached;
        if (m_undecodable.count(index)) return nullptr;
        const tinygltf::Image& image = m_model.images[index];
        const std::string place = "images[" + std::to_string(index) + "]";
        const size_t pixels = size_t(std::max(image.width, 0)) * size_t(std::max(image.height, 0));
        const int channels = image.component, bytes = image.bits / 8;
        if (pixels == 0 || channels < 1 || channels > 4 || (bytes != 1 && bytes != 2) ||
            image.image.size() < pixels * size_t(channels) * size_t(bytes)) {
            std::string why;
            const bool external = !image.uri.empty() && image.uri.rfind("data:", 0) != 0;
            const std::filesystem::path file = std::filesystem::path(m_base_dir) / image.uri;
            if (external && !std::filesystem::exists(file))
                why = "'" + image.uri + "' not found (looked for " + file.string() + ")";
            else if (external)
                why = "'" + image.uri + "' could not be decoded";
            else
                why = "the embedded image could not be decoded";
            m_scene.warnings.push_back(located(m_path, place, why + "; rendering without it"));
            m_undecodable.insert(index);
            return nullptr;
        }
        std::array<float, 256> srgb8;
        for (int v = 0; v < 256; ++v) srgb8[v] = srgb_to_linear(float(v) / 255.0f);
        auto value = [&](size_t i, int c, bool colour) {
            if (bytes == 1) {
                const uint8_t v = image.image[i * channels + c];
                return colour ? srgb8[v] : float(v) / 255.0f;
            }
            uint16_t v;
            std::memcpy(&v, image.image.data() + 2 * (i * channels + c), 2);
            return colour ? srgb_to_linear(float(v) / 65535.0f) : float(v) / 65535.0f;
        };
        std::vector<float> rgba(pixels * 4);
        for (size_t i = 0; i < pixels; ++i) {
            float* out = rgba.data() + 4 * i;
            if (channels <= 2) {  // grey, or grey and alpha
                out[0] = out[1] = out[2] = value(i, 0, true);
                out[3] = channels == 2 ? value(i, 1, false) : 1.0f;
            } else {
                for (int c = 0; c < 3; ++c) out[c] = value(i, c, true);
                out[3] = channels == 4 ? value(i, 3, false) : 1.0f;
            }
        }
        cached = std::move(rgba);
        return &*cached;
    }

    static constexpr int kNotRead = -2;  // m_texture_of: not looked at yet (-1: drawn without)

    const std::string& m_path;
    const std::string m_base_dir;
    const tinygltf::Model& m_model;
    AccessorReader m_accessors;
    Scene m_scene;
    // build_mesh is const (it only reads the model); what its cleanup did is
    // summed here and handed to m_scene at the end.
    mutable MeshCleanup m_cleanup;
    std::vector<std::vector<int>> m_mesh_of;  // [mesh][primitive] -> Scene::meshes index
    std::vector<int> m_merged_of;             // [mesh] -> Scene::meshes index of its primitives merged
    std::vector<int> m_material_of, m_texture_of;
    std::vector<std::optional<std::vector<float>>> m_decoded;
    int m_default_material = -1;
    std::shared_ptr<SceneRig> m_rig = std::make_shared<SceneRig>();
    std::vector<int> m_rig_node_of;  // glTF node -> SceneRig::nodes index, -1 when not in the scene
    std::vector<int> m_skin_of;      // glTF skin -> SceneRig::skins index
    std::vector<PendingDeformer> m_pending;
    bool m_quantized = false;  // KHR_mesh_quantization is used
    std::set<int> m_undecodable;  // images drawn without
};

// tinygltf's messages may span lines; a toonkit error is one line.
std::string one_line(std::string text) {
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    for (size_t at = text.find('\n'); at != std::string::npos; at = text.find('\n', at)) text.replace(at, 1, "; ");
    return text;
}

// The glTF JSON with every buffer that has no uri and that no buffer view
// reads given an empty data URI; empty when there is none (or the JSON does
// not parse: tinygltf's own error stands then).
std::string with_unread_buffers_emptied(const std::string& json_text) {
    nlohmann::json j = nlohmann::json::parse(json_text, nullptr, false);
    if (j.is_discarded() || !j.contains("buffers") || !j["buffers"].is_array()) return {};
    std::set<int64_t> read;
    if (j.contains("bufferViews") && j["bufferViews"].is_array())
        for (const auto& view : j["bufferViews"])
            if (view.is_object() && view.contains("buffer") && view["buffer"].is_number_integer())
                read.insert(view["buffer"].get<int64_t>());
    bool changed = false;
    for (size_t i = 0; i < j["buffers"].size(); ++i) {
        nlohmann::json& buffer = j["buffers"][i];
        if (!buffer.is_object() || buffer.contains("uri") || read.count(int64_t(i))) continue;
        buffer["uri"] = "data:application/octet-stream;base64,AA==";  // one zero byte: tinygltf decodes no empty URI
        buffer["byteLength"] = 1;
        changed = true;
    }
    return changed ? j.dump() : std::string();
}

}  // namespace

Scene load_gltf(const std::string& path) {
    const std::string bytes = read_file_bytes(path);
    tinygltf::TinyGLTF loader;
    // External buffers (.bin) read by read_file_into: in one read, into
    // storage faulted in at once (tinygltf's own reader zero-fills first).
    loader.SetFsCallbacks({&tinygltf::FileExists, &tinygltf::ExpandFilePath,
                           [](std::vector<unsigned char>* out, std::string* err, const std::string& file, void*) {
                               std::string error;
                               const bool ok = read_file_into(*out, error, file);
                               if (err) *err += error;
                               return ok;
                           },
                           &tinygltf::WriteWholeFile, nullptr});
    // An image that cannot be decoded is left empty instead of failing the
    // whole file: the reader draws the scene without it and says so.
    loader.SetImageLoader(
        [](tinygltf::Image* image, const int index, std::string* err, std::string* warn, int width, int height,
           const unsigned char* bytes, int size, void* user) {
            std::string ignored;
            if (tinygltf::LoadImageData(image, index, &ignored, warn, width, height, bytes, size, user)) return true;
            (void)err;
            image->image.clear();
            image->width = image->height = image->component = image->bits = -1;
            return true;
        },
        nullptr);
    tinygltf::Model model;
    std::string error, warning;
    const std::string base_dir = std::filesystem::path(path).parent_path().string();
    const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
    const bool binary = bytes.size() >= 4 && bytes.compare(0, 4, "glTF") == 0;
    const bool ok = binary ? loader.LoadBinaryFromMemory(&model, &error, &warning, data, unsigned(bytes.size()), base_dir)
                           : loader.LoadASCIIFromString(&model, &error, &warning, bytes.data(),
                                                        unsigned(bytes.size()), base_dir);
    if (!ok && !binary && error.find("'uri' is missing") != std::string::npos) {
        // glTF 2.0 lets a buffer have no uri where no view reads it (an
        // exporter's leftover); tinygltf refuses every such buffer in a
        // .gltf file, so those are given an empty data URI and read again.
        const std::string patched = with_unread_buffers_emptied(bytes);
        if (!patched.empty()) {
            error.clear();
            warning.clear();
            model = tinygltf::Model();
            const bool again = loader.LoadASCIIFromString(&model, &error, &warning, patched.data(),
                                                          unsigned(patched.size()), base_dir);
            if (again) return GltfReader(path, base_dir, model).read();
        }
    }
    if (!ok) throw Error(located(path, "", one_line(error.empty() ? "not a valid glTF file" : error)));
    return GltfReader(path, base_dir, model).read();
}

}  // namespace toonkit
