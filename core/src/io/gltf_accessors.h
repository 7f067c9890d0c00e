// gltf_accessors.h (internal): a glTF file's accessors read as the
// specification defines them, every byte range checked before it is read:
// buffer views and strides, sparse substitutions, accessors without a view
// (zeros), normalized and quantized component types (KHR_mesh_quantization).
// gltf_loader.cpp reads meshes, skins and animations through it.
#pragma once

#include <tiny_gltf.h>

#include <cstddef>
#include <deque>
#include <initializer_list>
#include <string>
#include <vector>

namespace toonkit::gltf {

// The names the glTF JSON uses, for messages.
std::string type_name(int type);
std::string component_type_name(int component_type);

// One accessor's elements, checked against its buffer view and buffer.
struct Elements {
    const unsigned char* data = nullptr;
    size_t stride = 0, count = 0;
    int component_type = 0;
    bool normalized = false;
};

class AccessorReader {
public:
    AccessorReader(const std::string& path, const tinygltf::Model& model) : m_path(path), m_model(model) {}

    // Accessor `index`'s elements, of glTF type `type` and one of
    // `component_types`, checked against its buffer view and buffer; `place`
    // names it in messages. Sparse accessors and accessors without a view are
    // made dense, in storage the reader keeps.
    Elements elements(int index, const std::string& place, int type, std::initializer_list<int> component_types) const;
    // Every element as doubles, `components` per element; a non-finite value
    // is an error.
    std::vector<double> doubles(int accessor, const std::string& place, int type, size_t components,
                                std::initializer_list<int> component_types) const;
    // Component `c` of element `i` as a float (normalized integers mapped to [0, 1] or [-1, 1]).
    static float component(const Elements& e, size_t i, int c);

    [[noreturn]] void fail(const std::string& place, const std::string& message) const;

    static constexpr size_t kMostZeroElementBytes = size_t(256) << 20;

    // The component types of vertex attributes: glTF 2.0's, and with
    // KHR_mesh_quantization (what gltfpack and web pipelines write) also
    // integers, normalized or not, for positions and texture coordinates
    // and normalized signed ones for normals.
    static constexpr std::initializer_list<int> kFloatType = {TINYGLTF_COMPONENT_TYPE_FLOAT};
    static constexpr std::initializer_list<int> kTexcoordTypes = {
        TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT};
    static constexpr std::initializer_list<int> kQuantizedTypes = {
        TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
        TINYGLTF_COMPONENT_TYPE_SHORT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT};
    static constexpr std::initializer_list<int> kQuantizedNormalTypes = {
        TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE, TINYGLTF_COMPONENT_TYPE_SHORT};

private:
    const unsigned char* view_bytes(int view_index, size_t offset, size_t element_size, size_t count,
                                    const std::string& where, size_t& stride) const;
    Elements dense_copy(Elements e, const tinygltf::Accessor& accessor, const unsigned char* base,
                        const std::string& where) const;

    const std::string& m_path;
    const tinygltf::Model& m_model;
    mutable std::deque<std::vector<unsigned char>> m_dense;  // dense_copy's copies
};

}  // namespace toonkit::gltf
