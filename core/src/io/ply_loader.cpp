// ply_loader.cpp: PLY meshes (ascii, binary little and big endian): vertex
// positions, optional normals and texture coordinates, polygon faces.
#include "toonkit/error.h"
#include "toonkit/loaders.h"

#include "io/file_bytes.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <bit>
#include <cmath>
#include <charconv>
#include <cstring>
#include <sstream>

namespace toonkit {
namespace {

// A number read from the file, for a message: as an integer when it is one
// that fits, else as %.17g would write it (casting 1e30 or NaN to an integer
// is undefined behaviour; found by fuzz_ply).
std::string number_text(double v) {
    if (v == std::floor(v) && std::fabs(v) < 9.0e18) return std::to_string((long long)v);
    char text[32];
    std::snprintf(text, sizeof text, "%.17g", v);
    return text;
}

enum class Type { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

bool parse_type(const std::string& name, Type& type) {
    static const std::pair<const char*, Type> names[] = {
        {"char", Type::Int8},     {"int8", Type::Int8},     {"uchar", Type::UInt8},     {"uint8", Type::UInt8},
        {"short", Type::Int16},   {"int16", Type::Int16},   {"ushort", Type::UInt16},   {"uint16", Type::UInt16},
        {"int", Type::Int32},     {"int32", Type::Int32},   {"uint", Type::UInt32},     {"uint32", Type::UInt32},
        {"float", Type::Float32}, {"float32", Type::Float32}, {"double", Type::Float64}, {"float64", Type::Float64},
    };
    for (const auto& [n, t] : names)
        if (name == n) {
            type = t;
            return true;
        }
    return false;
}

size_t type_size(Type type) {
    switch (type) {
        case Type::Int8: case Type::UInt8: return 1;
        case Type::Int16: case Type::UInt16: return 2;
        case Type::Int32: case Type::UInt32: case Type::Float32: return 4;
        case Type::Float64: return 8;
    }
    return 0;
}

struct Property {
    std::string name;
    Type type = Type::Float32;
    bool is_list = false;
    Type count_type = Type::UInt8;
};

struct Element {
    std::string name;
    size_t count = 0;
    std::vector<Property> properties;
};

enum class Format { Ascii, BinaryLittle, BinaryBig };

// Reads the values of the body one at a time, and says where it is for messages.
class Body {
public:
    Body(const std::string& path, const std::string& bytes, size_t start, Format format, size_t line)
        : m_path(path), m_bytes(bytes), m_pos(start), m_format(format), m_line(line) {}

    // The position of the next value (its line in ascii, its byte offset in binary).
    size_t position() {
        if (m_format != Format::Ascii) return m_pos;
        skip_space();
        return m_line;
    }
    // Where the reader is, or where it was at `position` (a line or a byte offset).
    std::string where(size_t position) const {
        return (m_format == Format::Ascii ? "line " : "byte ") + std::to_string(position);
    }
    std::string where() { return where(position()); }
    [[noreturn]] void fail(const std::string& message) { throw Error(located(m_path, where(), message)); }

    // `element` and `item` only name the value in a message.
    double read(Type type, const std::string& element, size_t item) {
        return m_format == Format::Ascii ? read_ascii(element, item) : read_binary(type, element, item);
    }

private:
    [[noreturn]] void fail_end(const std::string& element, size_t item) {
        fail("unexpected end of file reading " + element + " " + std::to_string(item));
    }

    void skip_space() {
        while (m_pos < m_bytes.size() && std::isspace(static_cast<unsigned char>(m_bytes[m_pos]))) {
            if (m_bytes[m_pos] == '\n') ++m_line;
            ++m_pos;
        }
    }

    double read_ascii(const std::string& element, size_t item) {
        skip_space();
        if (m_pos >= m_bytes.size()) fail_end(element, item);
        size_t end = m_pos;
        while (end < m_bytes.size() && !std::isspace(static_cast<unsigned char>(m_bytes[end]))) ++end;
        const std::string token = m_bytes.substr(m_pos, end - m_pos);
        // from_chars, not strtod: the file's decimal point is '.' whatever
        // the process's locale (a host that set de_DE's ',' read "0.5" as 0).
        const char* first = token.data() + (token.size() > 1 && token[0] == '+' ? 1 : 0);
        const char* last = token.data() + token.size();
        double value = 0.0;
        const auto [stop, ec] = std::from_chars(first, last, value);
        if ((ec != std::errc() && ec != std::errc::result_out_of_range) || stop != last)
            fail(element + " " + std::to_string(item) + ": expected a number, found '" + token + "'");
        if (ec == std::errc::result_out_of_range) {
            // As strtod reads it: past the largest double, infinity (which
            // the mesh cleanup then drops); below the smallest, zero.
            const size_t e = token.find_first_of("eE");
            const bool tiny = e != std::string::npos && e + 1 < token.size() && token[e + 1] == '-';
            value = tiny ? 0.0 : (token[0] == '-' ? -HUGE_VAL : HUGE_VAL);
        }
        m_pos = end;
        return value;
    }

    double read_binary(Type type, const std::string& element, size_t item) {
        const size_t size = type_size(type);
        if (m_bytes.size() - m_pos < size) fail_end(element, item);
        unsigned char raw[8];
        std::memcpy(raw, m_bytes.data() + m_pos, size);
        const bool file_big = m_format == Format::BinaryBig;
        if (file_big != (std::endian::native == std::endian::big))
            for (size_t i = 0; i < size / 2; ++i) std::swap(raw[i], raw[size - 1 - i]);
        m_pos += size;
        auto as = [&](auto value) {
            std::memcpy(&value, raw, sizeof(value));
            return double(value);
        };
        switch (type) {
            case Type::Int8: return as(int8_t());
            case Type::UInt8: return as(uint8_t());
            case Type::Int16: return as(int16_t());
            case Type::UInt16: return as(uint16_t());
            case Type::Int32: return as(int32_t());
            case Type::UInt32: return as(uint32_t());
            case Type::Float32: return as(float());
            case Type::Float64: return as(double());
        }
        return 0.0;
    }

    const std::string& m_path;
    const std::string& m_bytes;
    size_t m_pos;
    Format m_format;
    size_t m_line;
};

int find_property(const Element& element, const char* name) {
    for (size_t i = 0; i < element.properties.size(); ++i)
        if (element.properties[i].name == name && !element.properties[i].is_list) return int(i);
    return -1;
}

}  // namespace

Scene load_ply(const std::string& path) {
    const std::string bytes = read_file_bytes(path);
    // Header: one keyword line at a time, up to end_header.
    size_t pos = 0, line = 0;
    auto next_line = [&](std::string& out) {
        if (pos >= bytes.size()) return false;
        size_t end = bytes.find('\n', pos);
        if (end == std::string::npos) end = bytes.size();
        out = bytes.substr(pos, end - pos);
        if (!out.empty() && out.back() == '\r') out.pop_back();
        pos = std::min(end + 1, bytes.size());
        ++line;
        return true;
    };
    auto header_error = [&](const std::string& message) {
        return Error(located(path, "line " + std::to_string(line), message));
    };
    std::string text;
    if (!next_line(text) || text != "ply") throw header_error("not a PLY file (no 'ply' magic line)");
    Format format = Format::Ascii;
    bool have_format = false, have_end = false;
    std::vector<Element> elements;
    while (next_line(text)) {
        std::istringstream words(text);
        std::string keyword;
        words >> keyword;
        if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
        if (keyword == "format") {
            std::string name, version;
            words >> name >> version;
            if (name == "ascii") format = Format::Ascii;
            else if (name == "binary_little_endian") format = Format::BinaryLittle;
            else if (name == "binary_big_endian") format = Format::BinaryBig;
            else throw header_error("unknown format '" + name + "'");
            have_format = true;
        } else if (keyword == "element") {
            Element element;
            long long count = -1;
            std::string count_text, rest;
            words >> element.name >> count_text;
            char* stop = nullptr;
            count = std::strtoll(count_text.c_str(), &stop, 10);
            // The whole word must be the count: "1e3" or "5x" are not counts.
            if (element.name.empty() || count_text.empty() || *stop != '\0' || count < 0 || (words >> rest))
                throw header_error("expected 'element <name> <count>'");
            element.count = size_t(count);
            elements.push_back(element);
        } else if (keyword == "property") {
            if (elements.empty()) throw header_error("property before any element");
            Property property;
            std::string type;
            words >> type;
            if (type == "list") {
                std::string count_type, item_type;
                words >> count_type >> item_type >> property.name;
                property.is_list = true;
                if (!parse_type(count_type, property.count_type) || !parse_type(item_type, property.type))
                    throw header_error("unknown list types '" + count_type + " " + item_type + "'");
            } else {
                words >> property.name;
                if (!parse_type(type, property.type)) throw header_error("unknown property type '" + type + "'");
            }
            if (property.name.empty()) throw header_error("property without a name");
            elements.back().properties.push_back(property);
        } else if (keyword == "end_header") {
            have_end = true;
            break;
        } else {
            throw header_error("unknown header keyword '" + keyword + "'");
        }
    }
    if (!have_end) throw header_error("unexpected end of file in the header (no end_header)");
    if (!have_format) throw Error(located(path, "header", "no format line"));

    const Element* vertex_element = nullptr;
    for (const Element& e : elements)
        if (e.name == "vertex") vertex_element = &e;
    if (!vertex_element) throw Error(located(path, "header", "no vertex element"));
    const int px = find_property(*vertex_element, "x"), py = find_property(*vertex_element, "y"),
              pz = find_property(*vertex_element, "z");
    if (px < 0 || py < 0 || pz < 0) throw Error(located(path, "header", "vertex element lacks x, y or z"));
    const int nx = find_property(*vertex_element, "nx"), ny = find_property(*vertex_element, "ny"),
              nz = find_property(*vertex_element, "nz");
    const bool has_normals = nx >= 0 && ny >= 0 && nz >= 0;
    int pu = -1, pv = -1;
    for (const auto& [u, v] : {std::pair{"u", "v"}, std::pair{"s", "t"}, std::pair{"texture_u", "texture_v"},
                               std::pair{"texture_s", "texture_t"}}) {
        if (pu < 0 && find_property(*vertex_element, u) >= 0 && find_property(*vertex_element, v) >= 0) {
            pu = find_property(*vertex_element, u);
            pv = find_property(*vertex_element, v);
        }
    }
    const size_t vertex_count = vertex_element->count;
    // Every property of every item takes at least one byte (a uchar, or a
    // digit in ASCII): a count the rest of the file cannot hold is corrupt,
    // and is refused before anything is allocated for it.
    {
        const double available = double(bytes.size() - pos);
        double needed = 0.0;
        for (const Element& e : elements) {
            needed += double(e.count) * double(std::max<size_t>(e.properties.size(), 1));
            if (needed > available)
                throw Error(located(path, "header",
                                    "element " + e.name + " " + std::to_string(e.count) +
                                        ": more items than the file's remaining " +
                                        std::to_string(bytes.size() - pos) + " bytes can hold"));
        }
    }

    Mesh mesh;
    mesh.name = path;
    reserve_prefaulted(mesh.positions, vertex_count);
    if (has_normals) reserve_prefaulted(mesh.normals, vertex_count);
    if (pu >= 0) reserve_prefaulted(mesh.uvs, vertex_count);

    Body body(path, bytes, pos, format, line + 1);
    std::vector<double> values;
    std::vector<uint32_t> polygon;
    for (const Element& element : elements) {
        const bool is_vertex = &element == vertex_element;
        // The face list: vertex_indices by the spec, vertex_index by some writers.
        int face_list = -1;
        if (element.name == "face") {
            for (size_t i = 0; i < element.properties.size(); ++i) {
                const Property& p = element.properties[i];
                if (p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index")) face_list = int(i);
            }
            if (face_list < 0) throw Error(located(path, "header", "face element has no vertex_indices list"));
            // Triangles, mostly; the count is bounded by the file's size (checked above).
            reserve_prefaulted(mesh.indices, mesh.indices.size() + 3 * element.count);
        }
        values.resize(element.properties.size());
        for (size_t item = 0; item < element.count; ++item) {
            for (size_t k = 0; k < element.properties.size(); ++k) {
                const Property& property = element.properties[k];
                if (!property.is_list) {
                    values[k] = body.read(property.type, element.name, item);
                    continue;
                }
                const size_t start = body.position();
                auto what = [&] { return element.name + " " + std::to_string(item); };
                const double count = body.read(property.count_type, element.name, item);
                // A polygon of a million corners is a corrupt count, not a face.
                if (!(count >= 0.0) || count != std::floor(count) || count > 1e6)
                    body.fail(what() + ": bad list count " + std::to_string(count));
                polygon.clear();
                for (size_t i = 0; i < size_t(count); ++i) {
                    const double index = body.read(property.type, element.name, item);
                    if (int(k) != face_list) continue;
                    if (!(index >= 0.0) || index >= double(vertex_count) || index != std::floor(index))
                        throw Error(located(path, body.where(start),
                                            what() + ": vertex index " + number_text(index) +
                                                " out of range (" + std::to_string(vertex_count) + " vertices)"));
                    polygon.push_back(uint32_t(index));
                }
                if (int(k) != face_list) continue;
                if (polygon.size() < 3)
                    throw Error(located(path, body.where(start), what() + " has " + std::to_string(polygon.size()) +
                                                         " vertices; a face needs at least 3"));
                for (size_t i = 1; i + 1 < polygon.size(); ++i)
                    mesh.indices.insert(mesh.indices.end(), {polygon[0], polygon[i], polygon[i + 1]});
            }
            if (!is_vertex) continue;
            mesh.positions.emplace_back(float(values[px]), float(values[py]), float(values[pz]));
            if (has_normals) mesh.normals.emplace_back(float(values[nx]), float(values[ny]), float(values[nz]));
            // PLY's v, like OBJ's, grows upwards; toonkit's (glTF's) grows downwards.
            if (pu >= 0) mesh.uvs.emplace_back(float(values[pu]), 1.0f - float(values[pv]));
        }
    }
    return make_single_mesh_scene(std::move(mesh), path);
}

}  // namespace toonkit
