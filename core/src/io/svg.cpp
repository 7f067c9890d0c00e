// The SVG writer (svg.h).
#include "toonkit/svg.h"

#include "toonkit/error.h"
#include "toonkit/image_io.h"

#include "composite/stroke_pieces.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

namespace toonkit {

namespace {

std::string hex_colour(const Vec3& linear) {
    char text[8];
    auto byte = [](float v) { return int(std::lround(linear_to_srgb(v) * 255.0f)); };
    std::snprintf(text, sizeof text, "#%02x%02x%02x", byte(linear.x), byte(linear.y), byte(linear.z));
    return text;
}

// The grey of a luminance mask that lets `alpha` through. librsvg (and the
// browsers) take a mask's luminance from its colour as written (sRGB
// values, not linearized), so the grey is alpha itself, quantized.
std::string mask_grey(float alpha) {
    char text[8];
    const int v = int(std::lround(std::clamp(alpha, 0.0f, 1.0f) * 255.0f));
    std::snprintf(text, sizeof text, "#%02x%02x%02x", v, v, v);
    return text;
}

// Names become ids: letters, digits, '-' and '_' kept, anything else '_',
// and a '_' before a first character XML does not allow to start a name.
std::string xml_id(const std::string& name, const char* empty) {
    std::string id = name.empty() ? empty : name;
    for (char& c : id)
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
    if (std::isdigit(static_cast<unsigned char>(id[0])) || id[0] == '-') id.insert(id.begin(), '_');
    return id;
}

// The document's ids, each given once.
struct Ids {
    std::set<std::string> used;
    std::string claim(const std::string& id) {
        std::string unique = id;
        for (int k = 2; used.count(unique); ++k) unique = id + "-" + std::to_string(k);
        used.insert(unique);
        return unique;
    }
};

bool finite(Vec2 p) { return std::isfinite(p.x) && std::isfinite(p.y); }

// A stroke a <polyline> draws as it is: round throughout, one width, colour
// and alpha, every point finite.
bool polyline_stroke(const Stroke& s) {
    if (s.cap != StrokeCap::Round || s.join != StrokeJoin::Round || s.points.empty()) return false;
    if (s.width.size() != s.points.size() || s.color.size() != s.points.size() || s.alpha.size() != s.points.size())
        return false;
    for (size_t i = 0; i < s.points.size(); ++i)
        if (!finite(s.points[i]) || s.width[i] != s.width[0] || s.color[i] != s.color[0] || s.alpha[i] != s.alpha[0])
            return false;
    return true;
}

void point(std::ostream& out, Vec2 p) { out << p.x << "," << p.y; }

// A piece's outline as path data, every subpath of positive shoelace area
// (stroke_pieces.h): an arc with sweep-flag 1 turns the same way.
void piece_path(std::ostream& out, const StrokePiece& p) {
    if (p.capsule()) {
        const float r = 0.5f * p.wa;
        if (!(r > 0.0f)) return;
        const Vec2 n(-p.dir.y, p.dir.x);
        if (p.length == 0.0f) {
            out << "M";
            point(out, p.a + Vec2(r, 0.0f));
            out << "A" << r << "," << r << " 0 1 1 ";
            point(out, p.a - Vec2(r, 0.0f));
            out << "A" << r << "," << r << " 0 1 1 ";
            point(out, p.a + Vec2(r, 0.0f));
            out << "Z";
            return;
        }
        out << "M";
        point(out, p.a - n * r);
        out << "L";
        point(out, p.b - n * r);
        out << "A" << r << "," << r << " 0 0 1 ";
        point(out, p.b + n * r);
        out << "L";
        point(out, p.a + n * r);
        out << "A" << r << "," << r << " 0 0 1 ";
        point(out, p.a - n * r);
        out << "Z";
        return;
    }
    for (const std::vector<Vec2>& poly : piece_polygons(p)) {
        for (size_t i = 0; i < poly.size(); ++i) {
            out << (i ? "L" : "M");
            point(out, poly[i]);
        }
        out << "Z";
    }
}

// One group's strokes. `mask`: the grey copy of a luminance mask (each shape
// widened by a pixel) instead of the colours. `shape_ids` names the masks of
// the outline a stroke of several colours takes.
void write_strokes(std::ostream& out, const std::vector<const Stroke*>& strokes, bool mask, const char* indent,
                   Ids& ids, const std::string& shape_ids) {
    // The group's polyline paint: its first polyline stroke's.
    const Stroke* first = nullptr;
    for (const Stroke* s : strokes)
        if (polyline_stroke(*s)) {
            first = s;
            break;
        }
    std::vector<StrokePiece> pieces;
    for (const Stroke* s : strokes) {
        if (polyline_stroke(*s)) {
            out << indent << "<polyline points=\"";
            for (size_t i = 0; i < s->points.size(); ++i) {
                if (i) out << " ";
                point(out, s->points[i]);
            }
            // A single point is drawn as a zero-length segment (a round dot).
            if (s->points.size() == 1) {
                out << " ";
                point(out, s->points[0]);
            }
            out << "\"";
            if (mask)
                out << " stroke=\"" << mask_grey(s->alpha[0]) << "\" stroke-width=\"" << s->width[0] + 2.0f << "\"";
            else {
                if (s->color[0] != first->color[0]) out << " stroke=\"" << hex_colour(s->color[0]) << "\"";
                if (s->width[0] != first->width[0]) out << " stroke-width=\"" << s->width[0] << "\"";
            }
            out << "/>\n";
            continue;
        }
        pieces.clear();
        stroke_pieces(*s, pieces);
        // Runs of pieces of one paint, one <path> each.
        std::vector<std::pair<std::string, std::string>> runs;  // paint, path data
        for (size_t i = 0; i < pieces.size();) {
            const std::string paint = mask ? mask_grey(pieces[i].alpha) : hex_colour(pieces[i].color);
            std::ostringstream d;
            d.precision(out.precision());
            size_t j = i;
            for (; j < pieces.size(); ++j) {
                const std::string next = mask ? mask_grey(pieces[j].alpha) : hex_colour(pieces[j].color);
                if (next != paint) break;
                piece_path(d, pieces[j]);
            }
            i = j;
            if (!d.str().empty()) runs.push_back({paint, d.str()});
        }
        if (runs.size() == 1 && !mask) {
            out << indent << "<path fill=\"" << runs[0].first << "\" stroke=\"none\" d=\"" << runs[0].second << "\"/>\n";
            continue;
        }
        // Several paints: pieces of two <path>s that only abut would each be
        // anti-aliased along the seam, which would show through. Each run is
        // widened by a pixel (a stroke of its paint) so that the later one
        // covers the seam; in the alpha mask that is all (its edges then let
        // the colour's own anti-aliasing through), and the colours are
        // masked by the stroke's own outline, so that its edge stays where
        // the pieces put it. (A mask, not a clip-path: librsvg clips a
        // shape's fill and stroke apart, and the two edges would add up.)
        std::string shape;
        if (!mask) {
            shape = ids.claim(shape_ids);
            out << indent << "<mask id=\"" << shape << "\" maskUnits=\"userSpaceOnUse\"><path fill=\"#ffffff\" d=\"";
            for (const auto& run : runs) out << run.second;
            out << "\"/></mask>\n" << indent << "<g mask=\"url(#" << shape << ")\">\n";
        }
        for (const auto& [paint, d] : runs)
            out << indent << (mask ? "" : "  ") << "<path fill=\"" << paint << "\" stroke=\"" << paint
                << "\" stroke-width=\"2\" d=\"" << d << "\"/>\n";
        if (!mask) out << indent << "</g>\n";
    }
}

// The attributes of a group of strokes: the polylines' paint.
void group_paint(std::ostream& out, const std::vector<const Stroke*>& strokes, bool mask) {
    out << " fill=\"none\"";
    for (const Stroke* s : strokes)
        if (polyline_stroke(*s)) {
            if (!mask) out << " stroke=\"" << hex_colour(s->color[0]) << "\" stroke-width=\"" << s->width[0] << "\"";
            break;
        }
    out << " stroke-linecap=\"round\" stroke-linejoin=\"round\"";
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

std::string svg_text(const std::vector<LineSetStrokes>& sets, int width, int height) {
    std::ostringstream out;
    out.precision(6);
    out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
        << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
        << "\" viewBox=\"0 0 " << width << " " << height << "\">\n";
    Ids ids;
    std::vector<StrokePiece> pieces;
    for (const LineSetStrokes& set : sets) {
        // One group per detector and kind, in the style's order (a detector's
        // lines may be of several kinds: silhouette, crease...).
        std::map<std::pair<int, std::string>, std::vector<const Stroke*>> groups;
        for (const Stroke& s : set.strokes)
            if (!s.points.empty()) groups[{s.detector, s.kind}].push_back(&s);
        const std::string set_id = ids.claim(xml_id(set.name, "lines"));
        // The set's alpha: one value, or varying over its pieces.
        bool first = true, varies = false;
        float alpha = 1.0f;
        for (const Stroke& s : set.strokes) {
            pieces.clear();
            stroke_pieces(s, pieces);
            for (const StrokePiece& p : pieces) {
                if (first) alpha = p.alpha;
                varies |= !first && p.alpha != alpha;
                first = false;
            }
        }
        std::map<std::string, int> count;  // how often an id is used in the set: a repeat gets the detector's index
        for (const auto& [key, group] : groups) ++count[xml_id(key.second, "lines")];
        std::vector<std::string> group_ids;
        for (const auto& [key, group] : groups) {
            std::string id = xml_id(key.second, "lines");
            if (count[id] > 1 && key.first >= 0) {
                id += '-';  // (appended apart: GCC 12 warns of a bogus overlap in "-" + string)
                id += std::to_string(key.first);
            }
            // Another set's group took it: this set's id before it.
            group_ids.push_back(ids.claim(ids.used.count(id) ? set_id + "-" + id : id));
        }
        std::string mask_id;
        if (varies) {
            mask_id = ids.claim(set_id + "-alpha");
            out << "  <defs>\n    <mask id=\"" << mask_id << "\" maskUnits=\"userSpaceOnUse\" x=\"0\" y=\"0\" width=\""
                << width << "\" height=\"" << height << "\">\n";
            for (const auto& [key, group] : groups) {
                out << "      <g";
                group_paint(out, group, true);
                out << ">\n";
                write_strokes(out, group, true, "        ", ids, "");
                out << "      </g>\n";
            }
            out << "    </mask>\n  </defs>\n";
        }
        out << "  <g id=\"" << set_id << "\" data-line-set=\"" << xml_escaped(set.name) << "\"";
        if (varies)
            out << " mask=\"url(#" << mask_id << ")\"";
        else if (alpha < 1.0f)
            out << " opacity=\"" << std::max(alpha, 0.0f) << "\"";
        out << ">\n";
        size_t g = 0;
        for (const auto& [key, group] : groups) {
            const auto& [detector, kind] = key;
            out << "    <g id=\"" << group_ids[g++] << "\" data-source=\"" << xml_escaped(kind.empty() ? "lines" : kind)
                << "\"";
            if (detector >= 0) out << " data-detector=\"" << detector << "\"";
            group_paint(out, group, false);
            out << ">\n";
            write_strokes(out, group, false, "      ", ids, group_ids[g - 1] + "-shape");
            out << "    </g>\n";
        }
        out << "  </g>\n";
    }
    out << "</svg>\n";
    return out.str();
}

void write_svg(const std::string& path, const std::vector<LineSetStrokes>& sets, int width, int height) {
    if (width <= 0 || height <= 0)
        throw Error(located(path, "", "SVG size " + std::to_string(width) + "x" + std::to_string(height) +
                                          " is not positive"));
    write_file_atomic(path, svg_text(sets, width, height));
}

}  // namespace toonkit
