// The SVG writer (svg.h).
#include "toonkit/svg.h"

#include "toonkit/error.h"
#include "toonkit/image_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

namespace toonkit {

namespace {

std::string hex_colour(const Vec3& linear) {
    char text[8];
    auto byte = [](float v) { return int(std::lround(linear_to_srgb(v) * 255.0f)); };
    std::snprintf(text, sizeof text, "#%02x%02x%02x", byte(linear.x), byte(linear.y), byte(linear.z));
    return text;
}

// Kinds become ids: letters, digits, '-' and '_' kept, anything else '_'.
std::string xml_id(const std::string& kind) {
    std::string id = kind.empty() ? "lines" : kind;
    for (char& c : id)
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
    return id;
}

}  // namespace

std::string xml_escaped(const std::string& text) {
    std::string out;
    for (char c : text) {
        switch (c) {
            case '&': out += "&amp;"; break;
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '"': out += "&quot;"; break;
            default: out += c;
        }
    }
    return out;
}

std::string svg_text(const std::vector<Polyline>& lines, int width, int height, const LineStyle& style) {
    std::ostringstream out;
    out.precision(6);
    out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
        << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
        << "\" viewBox=\"0 0 " << width << " " << height << "\">\n";
    // One group per detector and kind, in the style's order (a detector's
    // lines may be of several kinds: silhouette, crease...).
    std::map<std::pair<int, std::string>, std::vector<const Polyline*>> groups;
    for (const Polyline& line : lines)
        if (!line.points.empty()) groups[{line.detector, line.kind}].push_back(&line);
    std::map<std::string, int> ids;  // how often an id was used: a repeat gets the detector's index
    for (const auto& [key, group] : groups) ++ids[xml_id(key.second)];
    for (const auto& [key, group] : groups) {
        const auto& [detector, kind] = key;
        std::string id = xml_id(kind);
        if (ids[id] > 1 && detector >= 0) {
            id += '-';
            id += std::to_string(detector);
        }
        out << "  <g id=\"" << id << "\" data-source=\"" << xml_escaped(kind.empty() ? "lines" : kind) << "\"";
        if (detector >= 0) out << " data-detector=\"" << detector << "\"";
        out << " fill=\"none\" stroke=\"" << hex_colour(style.color) << "\" stroke-width=\""
            << style.width_pixels(height) << "\" stroke-linecap=\"round\" stroke-linejoin=\"round\">\n";
        for (const Polyline* line : group) {
            out << "    <polyline points=\"";
            for (size_t i = 0; i < line->points.size(); ++i)
                out << (i ? " " : "") << line->points[i].x << "," << line->points[i].y;
            // A single point is drawn as a zero-length segment (a round dot).
            if (line->points.size() == 1) out << " " << line->points[0].x << "," << line->points[0].y;
            out << "\"/>\n";
        }
        out << "  </g>\n";
    }
    out << "</svg>\n";
    return out.str();
}

void write_svg(const std::string& path, const std::vector<Polyline>& lines, int width, int height,
               const LineStyle& style) {
    if (width <= 0 || height <= 0)
        throw Error(located(path, "", "SVG size " + std::to_string(width) + "x" + std::to_string(height) +
                                          " is not positive"));
    write_file_atomic(path, svg_text(lines, width, height, style));
}

}  // namespace toonkit
