// gltf_accessors.cpp: glTF accessors read and checked (io/gltf_accessors.h).
#include "io/gltf_accessors.h"

#include "toonkit/error.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace toonkit::gltf {

// The names the glTF JSON uses, for messages.
std::string type_name(int type) {
    switch (type) {
        case TINYGLTF_TYPE_SCALAR: return "SCALAR";
        case TINYGLTF_TYPE_VEC2: return "VEC2";
        case TINYGLTF_TYPE_VEC3: return "VEC3";
        case TINYGLTF_TYPE_VEC4: return "VEC4";
        case TINYGLTF_TYPE_MAT2: return "MAT2";
        case TINYGLTF_TYPE_MAT3: return "MAT3";
        case TINYGLTF_TYPE_MAT4: return "MAT4";
        default: return std::to_string(type);
    }
}

std::string component_type_name(int component_type) {
    switch (component_type) {
        case TINYGLTF_COMPONENT_TYPE_BYTE: return "5120 (BYTE)";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return "5121 (UNSIGNED_BYTE)";
        case TINYGLTF_COMPONENT_TYPE_SHORT: return "5122 (SHORT)";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return "5123 (UNSIGNED_SHORT)";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: return "5125 (UNSIGNED_INT)";
        case TINYGLTF_COMPONENT_TYPE_FLOAT: return "5126 (FLOAT)";
        default: return std::to_string(component_type);
    }
}

void AccessorReader::fail(const std::string& place, const std::string& message) const {
    throw Error(located(m_path, place, message));
}

Elements AccessorReader::elements(int index, const std::string& place, int type, std::initializer_list<int> component_types) const {
    const std::string where = place + " (accessors[" + std::to_string(index) + "])";
    if (index < 0 || size_t(index) >= m_model.accessors.size()) fail(place, "accessor " + std::to_string(index) + " out of range");
    const tinygltf::Accessor& accessor = m_model.accessors[index];
    if (accessor.type != type)
        fail(where, "type " + type_name(accessor.type) + ", expected " + type_name(type));
    if (std::find(component_types.begin(), component_types.end(), accessor.componentType) == component_types.end()) {
        std::string allowed;
        for (int c : component_types) allowed += (allowed.empty() ? "" : ", ") + component_type_name(c);
        fail(where, "componentType " + component_type_name(accessor.componentType) + " is not allowed here (" +
                        allowed + ")");
    }
    Elements out;
    out.count = accessor.count;
    out.component_type = accessor.componentType;
    out.normalized = accessor.normalized;
    const size_t element_size = size_t(tinygltf::GetComponentSizeInBytes(accessor.componentType)) *
                                size_t(tinygltf::GetNumComponentsInType(accessor.type));
    if (accessor.bufferView < 0) {
        // An accessor without a view is zeros (glTF 2.0, 3.6.2.3), to be
        // filled by sparse values. Its count costs no bytes of the file,
        // so a tiny file could ask for any number of them: bounded here.
        if (out.count > kMostZeroElementBytes / element_size)
            fail(where, std::to_string(out.count) + " elements without a bufferView (zeros) is more than toonkit "
                        "makes (" + std::to_string(kMostZeroElementBytes >> 20) + " MB)");
        out.stride = element_size;
        return dense_copy(out, accessor, nullptr, where);
    }
    const unsigned char* base = view_bytes(accessor.bufferView, accessor.byteOffset, element_size,
                                           out.count, where, out.stride);
    if (!accessor.sparse.isSparse) {
        out.data = base;
        return out;
    }
    return dense_copy(out, accessor, base, where);
}


// The bytes of `count` elements of `element_size` at `offset` in a buffer
// view, checked to lie inside it; sets the view's stride.
const unsigned char* AccessorReader::view_bytes(int view_index, size_t offset, size_t element_size, size_t count,
                                const std::string& where, size_t& stride) const {
    if (view_index < 0 || size_t(view_index) >= m_model.bufferViews.size())
        fail(where, "bufferView " + std::to_string(view_index) + " out of range");
    const tinygltf::BufferView& view = m_model.bufferViews[view_index];
    if (view.buffer < 0 || size_t(view.buffer) >= m_model.buffers.size())
        fail(where, "buffer " + std::to_string(view.buffer) + " out of range");
    const tinygltf::Buffer& buffer = m_model.buffers[view.buffer];
    // Offsets, lengths and counts are unsigned 64-bit numbers from the
    // file: every bound is checked by subtraction and division, never by
    // a sum or product that could wrap around.
    if (view.byteOffset > buffer.data.size() || view.byteLength > buffer.data.size() - view.byteOffset)
        fail(where, "bufferViews[" + std::to_string(view_index) + "] (offset " +
                        std::to_string(view.byteOffset) + ", " + std::to_string(view.byteLength) +
                        " bytes) ends past the end of its buffer (" + std::to_string(buffer.data.size()) + " bytes)");
    stride = view.byteStride != 0 ? view.byteStride : element_size;
    if (stride < element_size)
        fail(where, "byteStride " + std::to_string(stride) + " is smaller than an element (" +
                        std::to_string(element_size) + " bytes)");
    if (count > 0) {
        const bool fits = offset <= view.byteLength && element_size <= view.byteLength - offset &&
                          count - 1 <= (view.byteLength - offset - element_size) / stride;
        if (!fits) {
            // The bytes needed, saturated rather than wrapped.
            const size_t most = std::numeric_limits<size_t>::max();
            const size_t span = count - 1 > (most - element_size) / stride ? most : stride * (count - 1) + element_size;
            const size_t end = span > most - offset ? most : offset + span;
            fail(where, std::to_string(count) + " elements need " +
                            (end == most ? "over 2^64" : std::to_string(end)) + " bytes but bufferViews[" +
                            std::to_string(view_index) + "] has " + std::to_string(view.byteLength));
        }
    }
    return buffer.data.data() + view.byteOffset + offset;
}

// A tightly packed copy of an accessor's elements (zeros where `base` is
// null) with its sparse substitutions applied (glTF 2.0, 3.6.2.3); kept
// for as long as the reader.
Elements AccessorReader::dense_copy(Elements e, const tinygltf::Accessor& accessor, const unsigned char* base,
                    const std::string& where) const {
    const size_t element_size = size_t(tinygltf::GetComponentSizeInBytes(accessor.componentType)) *
                                size_t(tinygltf::GetNumComponentsInType(accessor.type));
    std::vector<unsigned char>& bytes = m_dense.emplace_back(e.count * element_size, 0);
    if (base)
        for (size_t i = 0; i < e.count; ++i) std::memcpy(bytes.data() + i * element_size, base + i * e.stride, element_size);
    if (accessor.sparse.isSparse) {
        const auto& sparse = accessor.sparse;
        const std::string sparse_place = where + ".sparse";
        if (sparse.count < 0 || size_t(sparse.count) > e.count)
            fail(sparse_place, "count " + std::to_string(sparse.count) + " is more than the accessor's " +
                                   std::to_string(e.count) + " elements");
        const int index_type = sparse.indices.componentType;
        if (index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
            index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
            fail(sparse_place + ".indices", "componentType " + component_type_name(index_type) +
                                                " is not an unsigned integer type");
        const size_t index_size = size_t(tinygltf::GetComponentSizeInBytes(index_type));
        size_t index_stride = 0, value_stride = 0;
        const unsigned char* indices = view_bytes(sparse.indices.bufferView, size_t(sparse.indices.byteOffset),
                                                  index_size, size_t(sparse.count), sparse_place + ".indices",
                                                  index_stride);
        const unsigned char* values = view_bytes(sparse.values.bufferView, size_t(sparse.values.byteOffset),
                                                 element_size, size_t(sparse.count), sparse_place + ".values",
                                                 value_stride);
        // Sparse data is tightly packed whatever the views' strides say.
        size_t previous = 0;
        for (size_t k = 0; k < size_t(sparse.count); ++k) {
            uint32_t i = 0;
            if (index_size == 1) i = indices[k];
            else if (index_size == 2) { uint16_t v; std::memcpy(&v, indices + 2 * k, 2); i = v; }
            else std::memcpy(&i, indices + 4 * k, 4);
            if (i >= e.count || (k > 0 && i <= previous))
                fail(sparse_place + ".indices", "index " + std::to_string(i) + " at " + std::to_string(k) +
                                                    (i >= e.count ? " is out of range (" + std::to_string(e.count) + " elements)"
                                                                  : " does not increase"));
            previous = i;
            std::memcpy(bytes.data() + size_t(i) * element_size, values + k * element_size, element_size);
        }
    }
    e.data = bytes.data();
    e.stride = element_size;
    return e;
}

// Component `c` of element `i` as a float (normalized integers mapped to [0, 1]).
float AccessorReader::component(const Elements& e, size_t i, int c) {
    if (!e.data) return 0.0f;
    const unsigned char* p = e.data + i * e.stride;
    switch (e.component_type) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: {
            float v;
            std::memcpy(&v, p + 4 * c, 4);
            return v;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return float(p[c]) / (e.normalized ? 255.0f : 1.0f);
        case TINYGLTF_COMPONENT_TYPE_BYTE: {
            const float v = float(int8_t(p[c]));
            return e.normalized ? std::max(v / 127.0f, -1.0f) : v;
        }
        case TINYGLTF_COMPONENT_TYPE_SHORT: {
            int16_t v;
            std::memcpy(&v, p + 2 * c, 2);
            return e.normalized ? std::max(float(v) / 32767.0f, -1.0f) : float(v);
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
            uint16_t v;
            std::memcpy(&v, p + 2 * c, 2);
            return float(v) / (e.normalized ? 65535.0f : 1.0f);
        }
    }
    return 0.0f;
}

// Every element of a float accessor as doubles, `components` per element.
std::vector<double> AccessorReader::doubles(int accessor, const std::string& place, int type, size_t components,
                            std::initializer_list<int> component_types) const {
    const Elements e = elements(accessor, place, type, component_types);
    std::vector<double> out(e.count * components);
    for (size_t i = 0; i < e.count; ++i)
        for (size_t c = 0; c < components; ++c) {
            const float v = component(e, i, int(c));
            if (!std::isfinite(v))
                fail(place, "element " + std::to_string(i) + " is not a finite number");
            out[i * components + c] = v;
        }
    return out;
}

}  // namespace toonkit::gltf
