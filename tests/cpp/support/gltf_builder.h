// A glTF file built in a test: accessors appended to one buffer, written as
// a data URI, so each test makes the file it needs (test_animation.cpp,
// test_gltf_spec.cpp).
#pragma once

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace toonkit::test_support {

class GltfBuilder {
public:
    GltfBuilder() {
        j["asset"] = {{"version", "2.0"}};
        j["scenes"] = {{{"nodes", nlohmann::json::array()}}};
        j["scene"] = 0;
    }

    int accessor(const std::vector<float>& values, const std::string& type, int count) {
        return add(values.data(), values.size() * 4, 5126, type, count);
    }
    int accessor_u16(const std::vector<uint16_t>& values, const std::string& type, int count) {
        return add(values.data(), values.size() * 2, 5123, type, count);
    }
    // Any component type (5120 BYTE ... 5126 FLOAT), as raw bytes.
    int accessor_bytes(const void* data, size_t bytes, int component_type, const std::string& type, int count,
                       bool normalized = false) {
        const int index = add(data, bytes, component_type, type, count);
        if (normalized) j["accessors"][index]["normalized"] = true;
        return index;
    }
    int node(const nlohmann::json& n, bool root = true) {
        j["nodes"].push_back(n);
        const int index = int(j["nodes"].size()) - 1;
        if (root) j["scenes"][0]["nodes"].push_back(index);
        return index;
    }
    // One triangle at the origin, in the XY plane, facing +Z; `extra` adds
    // to the primitive, `attributes` to its attributes.
    int triangle_mesh(const nlohmann::json& extra = nlohmann::json::object(),
                      const nlohmann::json& attributes = nlohmann::json::object()) {
        const int p = accessor({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3", 3);
        const int n = accessor({0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
        nlohmann::json primitive = {{"attributes", {{"POSITION", p}, {"NORMAL", n}}}};
        primitive["attributes"].update(attributes);
        primitive.update(extra);
        j["meshes"].push_back({{"primitives", {primitive}}});
        return int(j["meshes"].size()) - 1;
    }
    void animation(const std::string& name, const std::vector<nlohmann::json>& channels) {
        nlohmann::json a = {{"name", name}, {"channels", nlohmann::json::array()}, {"samplers", nlohmann::json::array()}};
        for (const auto& c : channels) {
            a["samplers"].push_back(c["sampler"]);
            a["channels"].push_back(
                {{"sampler", int(a["samplers"].size()) - 1}, {"target", {{"node", c["node"]}, {"path", c["path"]}}}});
        }
        j["animations"].push_back(a);
    }
    nlohmann::json channel(int node, const std::string& path, const std::vector<float>& times,
                           const std::vector<float>& values, const std::string& type,
                           const std::string& interpolation = "LINEAR") {
        const int components = type == "VEC4" ? 4 : type == "VEC3" ? 3 : 1;
        const int in = accessor(times, "SCALAR", int(times.size()));
        const int out = accessor(values, type, int(values.size()) / components);
        return {{"node", node}, {"path", path}, {"sampler", {{"input", in}, {"output", out}, {"interpolation", interpolation}}}};
    }

    // The file as glTF JSON (`name` ending in .gltf) or as a GLB holding
    // only the JSON chunk (`name` ending in .glb): the buffer is a data URI
    // in both.
    std::string write(const std::string& name) {
        static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        std::string b64;
        for (size_t i = 0; i < m_bytes.size(); i += 3) {
            const uint32_t v = uint32_t(m_bytes[i]) << 16 | (i + 1 < m_bytes.size() ? uint32_t(m_bytes[i + 1]) << 8 : 0) |
                               (i + 2 < m_bytes.size() ? uint32_t(m_bytes[i + 2]) : 0);
            b64 += digits[v >> 18 & 63];
            b64 += digits[v >> 12 & 63];
            b64 += i + 1 < m_bytes.size() ? digits[v >> 6 & 63] : '=';
            b64 += i + 2 < m_bytes.size() ? digits[v & 63] : '=';
        }
        j["buffers"] = {{{"byteLength", m_bytes.size()}, {"uri", "data:application/octet-stream;base64," + b64}}};
        const auto dir = std::filesystem::temp_directory_path() / "toonkit_gltf_builder";
        std::filesystem::create_directories(dir);
        const std::string path = (dir / name).string();
        std::string text = j.dump();
        if (name.size() > 4 && name.compare(name.size() - 4, 4, ".glb") == 0) {
            while (text.size() % 4) text += ' ';
            const auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
            text = "glTF" + u32(2) + u32(uint32_t(12 + 8 + text.size())) + u32(uint32_t(text.size())) + "JSON" + text;
        }
        std::ofstream(path, std::ios::binary) << text;
        return path;
    }

    nlohmann::json j;

private:
    int add(const void* data, size_t bytes, int component_type, const std::string& type, int count) {
        while (m_bytes.size() % 4) m_bytes.push_back(0);
        const size_t offset = m_bytes.size();
        m_bytes.resize(offset + bytes);
        std::memcpy(m_bytes.data() + offset, data, bytes);
        j["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}});
        j["accessors"].push_back({{"bufferView", int(j["bufferViews"].size()) - 1},
                                  {"componentType", component_type},
                                  {"type", type},
                                  {"count", count}});
        if (type == "VEC3" && component_type == 5126 && count > 0) {
            std::vector<float> v(size_t(count) * 3);
            std::memcpy(v.data(), data, v.size() * 4);
            std::vector<float> lo(3, INFINITY), hi(3, -INFINITY);
            for (size_t i = 0; i < v.size(); ++i) lo[i % 3] = std::min(lo[i % 3], v[i]), hi[i % 3] = std::max(hi[i % 3], v[i]);
            j["accessors"].back()["min"] = lo;
            j["accessors"].back()["max"] = hi;
        }
        return int(j["accessors"].size()) - 1;
    }
    std::vector<unsigned char> m_bytes;
};

}  // namespace toonkit::test_support
