// The stroke builder (stroke_builder.h): selection, chaining, splitting,
// resampling, modifiers and dashes of one line set.
#include "toonkit/stroke_builder.h"

#include "toonkit/error.h"
#include "toonkit/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <unordered_map>

namespace toonkit {

const char* to_string(StrokeCap cap) {
    switch (cap) {
        case StrokeCap::Butt: return "butt";
        case StrokeCap::Round: return "round";
        case StrokeCap::Square: return "square";
    }
    return "?";
}

const char* to_string(StrokeJoin join) {
    switch (join) {
        case StrokeJoin::Round: return "round";
        case StrokeJoin::Bevel: return "bevel";
        case StrokeJoin::Miter: return "miter";
    }
    return "?";
}

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Ends closer than this (working pixels) are one point for chaining: the
// generators write a vertex shared by two chains from one computation, so
// they agree to the bit; the margin only absorbs a different rounding path.
constexpr float kJoinDistance = 1e-3f;

// One point of a stroke while it is built: everything a modifier reads and
// writes, interpolated together when a segment is cut.
struct StrokePoint {
    Vec2 p;
    Vec3 view{kNaN};  // camera space; NaN: an image-space line
    float angle = kNaN;
    float curvature = kNaN;
    int material = -1;
    float width = 0.0f;
    Vec3 color{0.0f};
    float alpha = 1.0f;
};

StrokePoint lerp(const StrokePoint& a, const StrokePoint& b, float t) {
    StrokePoint r;
    r.p = a.p + (b.p - a.p) * t;
    r.view = a.view + (b.view - a.view) * t;
    r.angle = a.angle + (b.angle - a.angle) * t;
    r.curvature = a.curvature + (b.curvature - a.curvature) * t;
    r.material = t < 0.5f ? a.material : b.material;
    r.width = a.width + (b.width - a.width) * t;
    r.color = a.color + (b.color - a.color) * t;
    r.alpha = a.alpha + (b.alpha - a.alpha) * t;
    return r;
}

struct Chain {
    std::vector<StrokePoint> points;
    std::string kind;
    int detector = -1;
    int qi = 0;
};

Chain chain_of(const Polyline& line) {
    Chain c;
    c.kind = line.kind;
    c.detector = line.detector;
    c.qi = line.qi;
    c.points.resize(line.points.size());
    for (size_t i = 0; i < line.points.size(); ++i) {
        StrokePoint& q = c.points[i];
        q.p = line.points[i];
        if (i < line.view.size()) q.view = line.view[i];
        if (i < line.angle.size()) q.angle = line.angle[i];
        q.material = line.material;
    }
    return c;
}

// Chains of the selected lines joined end to end where exactly two ends
// meet. Ends are keyed on their position rounded to kJoinDistance, and also
// looked up in the neighbouring cells so that two ends on either side of a
// cell border still meet.
std::vector<Chain> chain_lines(std::vector<Chain> pieces) {
    struct End {
        size_t piece;
        bool tail;  // the piece's last point (else its first)
        Vec2 p;     // where it is (pieces move into chains as they join)
    };
    auto key = [](Vec2 p, int dx, int dy) {
        const int64_t x = int64_t(std::floor(p.x / kJoinDistance)) + dx, y = int64_t(std::floor(p.y / kJoinDistance)) + dy;
        return uint64_t(x) * 0x9E3779B97F4A7C15ull ^ uint64_t(y);
    };
    std::unordered_multimap<uint64_t, End> ends;
    ends.reserve(pieces.size() * 2);
    for (size_t i = 0; i < pieces.size(); ++i) {
        if (pieces[i].points.empty()) continue;
        const Vec2 head = pieces[i].points.front().p, tail = pieces[i].points.back().p;
        ends.emplace(key(head, 0, 0), End{i, false, head});
        ends.emplace(key(tail, 0, 0), End{i, true, tail});
    }
    // The ends within kJoinDistance of `p` (itself among them).
    auto ends_at = [&](Vec2 p) {
        std::vector<End> found;
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
                auto [b, e] = ends.equal_range(key(p, dx, dy));
                for (auto it = b; it != e; ++it)
                    if (glm::length(it->second.p - p) <= kJoinDistance) found.push_back(it->second);
            }
        return found;
    };
    std::vector<bool> used(pieces.size(), false);
    std::vector<Chain> out;
    for (size_t start = 0; start < pieces.size(); ++start) {
        if (used[start] || pieces[start].points.empty()) continue;
        used[start] = true;
        Chain chain = std::move(pieces[start]);
        const int qi = chain.qi;
        // Forward from the tail, then backward from the head.
        for (bool forward : {true, false}) {
            for (;;) {
                const Vec2 at = forward ? chain.points.back().p : chain.points.front().p;
                // Where exactly two ends meet: the chain's own and the next piece's.
                std::optional<End> next;
                const std::vector<End> here = ends_at(at);
                if (here.size() == 2) {
                    for (const End& e : here)
                        if (!used[e.piece] && pieces[e.piece].qi == qi) next = e;
                }
                if (!next) break;
                used[next->piece] = true;
                std::vector<StrokePoint> pts = std::move(pieces[next->piece].points);
                // Oriented to continue the chain: a piece met at its tail runs backwards.
                if (forward == next->tail) std::reverse(pts.begin(), pts.end());
                if (forward) chain.points.insert(chain.points.end(), pts.begin() + 1, pts.end());
                else chain.points.insert(chain.points.begin(), pts.begin(), pts.end() - 1);
            }
        }
        out.push_back(std::move(chain));
    }
    return out;
}

float stroke_length(const std::vector<StrokePoint>& pts) {
    float length = 0.0f;
    for (size_t i = 1; i < pts.size(); ++i) length += glm::length(pts[i].p - pts[i - 1].p);
    return length;
}

// Split where the 2D direction turns by more than `degrees`.
void split_at_angles(std::vector<Chain>& chains, float degrees) {
    const float cos_limit = std::cos(degrees * float(M_PI) / 180.0f);
    std::vector<Chain> out;
    for (Chain& c : chains) {
        size_t begin = 0;
        for (size_t i = 1; i + 1 < c.points.size(); ++i) {
            const Vec2 a = c.points[i].p - c.points[i - 1].p, b = c.points[i + 1].p - c.points[i].p;
            const float la = glm::length(a), lb = glm::length(b);
            if (!(la > 0.0f && lb > 0.0f)) continue;
            if (glm::dot(a, b) / (la * lb) < cos_limit) {
                Chain piece{{c.points.begin() + ptrdiff_t(begin), c.points.begin() + ptrdiff_t(i) + 1}, c.kind,
                            c.detector, c.qi};
                out.push_back(std::move(piece));
                begin = i;
            }
        }
        if (begin == 0) {
            out.push_back(std::move(c));
        } else {
            Chain piece{{c.points.begin() + ptrdiff_t(begin), c.points.end()}, c.kind, c.detector, c.qi};
            out.push_back(std::move(piece));
        }
    }
    chains = std::move(out);
}

// The parts of `pts` between arc lengths [s0, s1], cut points interpolated.
std::vector<StrokePoint> sub_stroke(const std::vector<StrokePoint>& pts, const std::vector<float>& arc, float s0,
                                    float s1) {
    std::vector<StrokePoint> out;
    auto at = [&](float s) {
        const size_t i = size_t(std::upper_bound(arc.begin(), arc.end(), s) - arc.begin());
        if (i == 0) return pts.front();
        if (i >= arc.size()) return pts.back();
        const float len = arc[i] - arc[i - 1];
        return lerp(pts[i - 1], pts[i], len > 0.0f ? (s - arc[i - 1]) / len : 0.0f);
    };
    out.push_back(at(s0));
    for (size_t i = 0; i < pts.size(); ++i)
        if (arc[i] > s0 && arc[i] < s1) out.push_back(pts[i]);
    out.push_back(at(s1));
    return out;
}

std::vector<float> arc_lengths(const std::vector<StrokePoint>& pts) {
    std::vector<float> arc(pts.size(), 0.0f);
    for (size_t i = 1; i < pts.size(); ++i) arc[i] = arc[i - 1] + glm::length(pts[i].p - pts[i - 1].p);
    return arc;
}

void split_at_length(std::vector<Chain>& chains, float length) {
    std::vector<Chain> out;
    for (Chain& c : chains) {
        const std::vector<float> arc = arc_lengths(c.points);
        const float total = arc.empty() ? 0.0f : arc.back();
        if (!(total > length)) {
            out.push_back(std::move(c));
            continue;
        }
        const int pieces = int(std::ceil(total / length));
        for (int k = 0; k < pieces; ++k)
            out.push_back(Chain{sub_stroke(c.points, arc, total * float(k) / float(pieces),
                                           total * float(k + 1) / float(pieces)),
                                c.kind, c.detector, c.qi});
    }
    chains = std::move(out);
}

// A silhouette on a mesh follows its edges and zigzags across the smooth
// outline, so the turn at each vertex measures the zigzag, not the surface
// (bench/figures/issue26/README.md, "Against Freestyle"). The points are
// first smoothed once with the kernel [1, 2, 1] / 4, which takes out a
// zigzag of period two exactly, and the turn is then taken between chords
// to points this many median segment lengths before and after.
constexpr float kCurvatureWindow = 3.0f;

// 3D curvature at each point with 3D neighbours on both sides: on the
// smoothed points, the turning angle between the chords to the points
// kCurvatureWindow median segments before and after it (or the ends) over
// the mean of their lengths; an end takes its neighbour's. A regular polygon
// of radius R sampled every theta gives k theta / (2 R s sin(k theta / 2))
// with k segments in a window and s = (1 + cos theta) / 2 (the smoothing's
// shrinking), 1/R as theta shrinks.
void curvatures(std::vector<StrokePoint>& pts) {
    const size_t n = pts.size();
    if (n < 3) return;
    std::vector<Vec3> q(n);
    q[0] = pts[0].view;
    q[n - 1] = pts[n - 1].view;
    for (size_t i = 1; i + 1 < n; ++i) q[i] = 0.25f * pts[i - 1].view + 0.5f * pts[i].view + 0.25f * pts[i + 1].view;
    std::vector<float> arc(n, 0.0f), lengths;
    for (size_t i = 1; i < n; ++i) {
        const float len = glm::length(q[i] - q[i - 1]);
        if (!std::isfinite(len)) return;  // no 3D positions (an image-space line)
        arc[i] = arc[i - 1] + len;
        lengths.push_back(len);
    }
    std::nth_element(lengths.begin(), lengths.begin() + ptrdiff_t(lengths.size() / 2), lengths.end());
    // (A hair less, so that points exactly the window apart count despite rounding.)
    const float window = kCurvatureWindow * lengths[lengths.size() / 2] * (1.0f - 1e-4f);
    size_t j = 0, k = 0;
    for (size_t i = 1; i + 1 < n; ++i) {
        while (j + 1 < i && arc[i] - arc[j + 1] >= window) ++j;
        k = std::max(k, i + 1);
        while (k + 1 < n && arc[k] - arc[i] < window) ++k;
        const Vec3 a = q[i] - q[j], b = q[k] - q[i];
        const float la = glm::length(a), lb = glm::length(b);
        if (!(la > 0.0f && lb > 0.0f)) continue;  // repeated points
        const float c = std::clamp(glm::dot(a, b) / (la * lb), -1.0f, 1.0f);
        pts[i].curvature = std::acos(c) / (0.5f * (la + lb));
    }
    pts[0].curvature = pts[1].curvature;
    pts[n - 1].curvature = pts[n - 2].curvature;
}

void resample(std::vector<StrokePoint>& pts, float longest) {
    std::vector<StrokePoint> out;
    out.reserve(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
        if (i > 0) {
            const float len = glm::length(pts[i].p - pts[i - 1].p);
            const int cuts = int(std::ceil(len / longest));
            for (int k = 1; k < cuts; ++k) out.push_back(lerp(pts[i - 1], pts[i], float(k) / float(cuts)));
        }
        out.push_back(pts[i]);
    }
    pts = std::move(out);
}

float mix(float before, float after, float influence) { return before + (after - before) * influence; }

void apply_modifier(const StrokeModifier& m, std::vector<StrokePoint>& pts, float base_width, const Scene* scene) {
    const std::vector<float> arc = arc_lengths(pts);
    const float total = arc.empty() ? 0.0f : arc.back();
    for (size_t i = 0; i < pts.size(); ++i) {
        StrokePoint& q = pts[i];
        if (m.input == StrokeModifier::Input::Material) {
            if (scene && q.material >= 0 && size_t(q.material) < scene->materials.size())
                q.color = glm::mix(q.color, Vec3(scene->materials[size_t(q.material)].base_color), m.influence);
            continue;
        }
        float x = kNaN;
        switch (m.input) {
            case StrokeModifier::Input::Along: x = total > 0.0f ? arc[i] / total : 0.0f; break;
            case StrokeModifier::Input::Distance: x = glm::length(q.view); break;
            case StrokeModifier::Input::CreaseAngle: x = q.angle; break;
            case StrokeModifier::Input::Curvature: x = q.curvature; break;
            case StrokeModifier::Input::Material: break;
        }
        if (std::isnan(x)) continue;
        const float t = std::clamp((x - m.range_min) / (m.range_max - m.range_min), 0.0f, 1.0f);
        switch (m.channel) {
            case StrokeModifier::Channel::Thickness: {
                const float v = curve_value(m.curve, t);
                const float w = m.blend == StrokeModifier::Blend::Multiply ? q.width * v
                                : m.blend == StrokeModifier::Blend::Replace ? base_width * v
                                                                             : q.width + base_width * v;
                q.width = std::max(mix(q.width, w, m.influence), 0.0f);
                break;
            }
            case StrokeModifier::Channel::Alpha: {
                const float v = curve_value(m.curve, t);
                const float a = m.blend == StrokeModifier::Blend::Multiply ? q.alpha * v
                                : m.blend == StrokeModifier::Blend::Replace ? v
                                                                             : q.alpha + v;
                q.alpha = std::clamp(mix(q.alpha, a, m.influence), 0.0f, 1.0f);
                break;
            }
            case StrokeModifier::Channel::Color: {
                const Vec3 v = curve_value(m.colors, t);
                const Vec3 c = m.blend == StrokeModifier::Blend::Multiply ? q.color * v
                               : m.blend == StrokeModifier::Blend::Replace ? v
                                                                            : q.color + v;
                q.color = glm::clamp(glm::mix(q.color, c, m.influence), Vec3(0.0f), Vec3(1.0f));
                break;
            }
            case StrokeModifier::Channel::Function: break;  // call_function, for the whole set
        }
    }
}

Stroke to_stroke(const std::vector<StrokePoint>& pts, const Chain& from, const LineStyle& style) {
    Stroke s;
    s.cap = style.cap;
    s.join = style.join;
    s.kind = from.kind;
    s.detector = from.detector;
    s.points.reserve(pts.size());
    s.width.reserve(pts.size());
    s.color.reserve(pts.size());
    s.alpha.reserve(pts.size());
    for (const StrokePoint& q : pts) {
        s.points.push_back(q.p);
        s.width.push_back(q.width);
        s.color.push_back(q.color);
        s.alpha.push_back(q.alpha);
    }
    return s;
}

bool contains(const std::vector<std::string>& names, const std::string& name) {
    return std::find(names.begin(), names.end(), name) != names.end();
}

std::mutex& functions_mutex() {
    static std::mutex m;
    return m;
}
std::map<std::string, StrokeFunction>& functions() {
    static std::map<std::string, StrokeFunction> f;
    return f;
}

// The set's chains through a registered function, in output pixels.
void call_function(const std::string& name, std::vector<Chain>& chains, const LineStyle& style, float ssaa) {
    StrokeFunction fn;
    {
        std::lock_guard lock(functions_mutex());
        const auto it = functions().find(name);
        if (it == functions().end()) throw Error("stroke function '" + name + "' is no longer registered");
        fn = it->second;
    }
    std::vector<Stroke> strokes;
    strokes.reserve(chains.size());
    for (const Chain& c : chains) {
        Stroke s = to_stroke(c.points, c, style);
        for (Vec2& p : s.points) p /= ssaa;
        for (float& w : s.width) w /= ssaa;
        strokes.push_back(std::move(s));
    }
    fn(strokes);
    std::vector<Chain> edited;
    edited.reserve(strokes.size());
    for (size_t k = 0; k < strokes.size(); ++k) {
        const Stroke& s = strokes[k];
        const size_t n = s.points.size();
        if (s.width.size() != n || s.color.size() != n || s.alpha.size() != n)
            throw Error("stroke function '" + name + "': stroke " + std::to_string(k) + " has " + std::to_string(n) +
                        " points but " + std::to_string(s.width.size()) + " widths, " +
                        std::to_string(s.color.size()) + " colours and " + std::to_string(s.alpha.size()) +
                        " alphas");
        // The same points: what the function did not see (3D positions,
        // angles, materials) stays; new ones have none.
        const bool same = k < chains.size() && chains[k].points.size() == n;
        Chain c;
        if (same) c = std::move(chains[k]);
        else {
            c.kind = s.kind;
            c.detector = s.detector;
            c.points.resize(n);
        }
        for (size_t i = 0; i < n; ++i) {
            StrokePoint& q = c.points[i];
            q.p = s.points[i] * ssaa;
            q.width = std::max(s.width[i] * ssaa, 0.0f);
            q.color = s.color[i];
            q.alpha = std::clamp(s.alpha[i], 0.0f, 1.0f);
            if (!(std::isfinite(q.p.x) && std::isfinite(q.p.y) && std::isfinite(q.width)))
                throw Error("stroke function '" + name + "': stroke " + std::to_string(k) + " point " +
                            std::to_string(i) + " is not finite");
        }
        edited.push_back(std::move(c));
    }
    chains = std::move(edited);
}

}  // namespace

float curve_value(const std::vector<std::pair<float, float>>& curve, float t) {
    if (curve.empty()) return 1.0f;
    if (t <= curve.front().first) return curve.front().second;
    for (size_t i = 1; i < curve.size(); ++i)
        if (t <= curve[i].first) {
            const auto& [t0, v0] = curve[i - 1];
            const auto& [t1, v1] = curve[i];
            return v0 + (v1 - v0) * (t - t0) / (t1 - t0);
        }
    return curve.back().second;
}

Vec3 curve_value(const std::vector<std::pair<float, Vec3>>& curve, float t) {
    if (curve.empty()) return Vec3(1.0f);
    if (t <= curve.front().first) return curve.front().second;
    for (size_t i = 1; i < curve.size(); ++i)
        if (t <= curve[i].first) {
            const auto& [t0, v0] = curve[i - 1];
            const auto& [t1, v1] = curve[i];
            return v0 + (v1 - v0) * ((t - t0) / (t1 - t0));
        }
    return curve.back().second;
}

void register_stroke_function(const std::string& name, StrokeFunction fn) {
    std::lock_guard lock(functions_mutex());
    if (fn) functions()[name] = std::move(fn);
    else functions().erase(name);
}

std::vector<std::string> stroke_function_names() {
    std::lock_guard lock(functions_mutex());
    std::vector<std::string> names;
    for (const auto& [name, fn] : functions()) names.push_back(name);
    return names;
}

LineSetStrokes plain_line_set(const std::vector<Polyline>& lines, float width_px, const LineStyle& style,
                              const std::string& name) {
    LineSetStrokes set;
    set.name = name;
    set.antialias = style.antialias;
    set.mask_width = width_px;
    set.mask_color = style.color;
    set.mask_alpha = style.alpha;
    set.strokes.reserve(lines.size());
    for (const Polyline& line : lines) {
        Stroke s;
        s.points = line.points;
        s.width.assign(line.points.size(), width_px);
        s.color.assign(line.points.size(), style.color);
        s.alpha.assign(line.points.size(), style.alpha);
        s.kind = line.kind;
        s.detector = line.detector;
        set.strokes.push_back(std::move(s));
    }
    return set;
}

bool selects_type(const LineSelection& select, const std::string& kind, const std::string& plugin) {
    return select.edge_types.empty() || contains(select.edge_types, kind) || contains(select.edge_types, plugin);
}

bool selects_line(const LineSelection& select, const Polyline& line, const StrokeFrame& frame) {
    if (line.qi < select.qi_min || line.qi > select.qi_max) return false;
    const std::string& plugin = line.detector >= 0 && size_t(line.detector) < frame.detector_plugins.size()
                                    ? frame.detector_plugins[size_t(line.detector)]
                                    : line.kind;
    if (!selects_type(select, line.kind, plugin)) return false;
    auto instance_named = [&](int i) {
        return frame.scene && i >= 0 && size_t(i) < frame.scene->instances.size() &&
               contains(select.objects, frame.scene->instances[size_t(i)].name);
    };
    if (!select.objects.empty() && !instance_named(line.instance) && !instance_named(line.instance_b)) return false;
    auto material_named = [&](int m) {
        return frame.scene && m >= 0 && size_t(m) < frame.scene->materials.size() &&
               contains(select.materials, frame.scene->materials[size_t(m)].name);
    };
    if (!select.materials.empty() && !material_named(line.material) && !material_named(line.material_b)) return false;
    return true;
}

LineSetStrokes build_line_set(const LineSet& set, const std::vector<Polyline>& lines, const StrokeFrame& frame) {
    const LineStyle& st = set.style;
    const float ssaa = float(std::max(frame.ssaa, 1));
    auto working = [&](float length) { return st.pixels(length, frame.output_height) * ssaa; };
    const float width = working(st.width);

    LineSetStrokes out;
    out.name = set.name;
    out.antialias = st.antialias;
    out.mask_width = width;
    out.mask_color = st.color;
    out.mask_alpha = st.alpha;

    if (st.plain()) {
        // Selecting every line (the default set, when no other set asked for
        // hidden lines) takes them as they are, without a copy.
        const bool all = set.select.edge_types.empty() && set.select.objects.empty() &&
                         set.select.materials.empty() && set.select.qi_min == 0 && set.select.qi_max == 0 &&
                         std::none_of(lines.begin(), lines.end(), [](const Polyline& l) { return l.qi != 0; });
        std::vector<Polyline> selected;
        if (!all)
            for (const Polyline& line : lines)
                if (selects_line(set.select, line, frame)) selected.push_back(line);
        LineSetStrokes plain = plain_line_set(all ? lines : selected, width, st, set.name);
        std::erase_if(plain.strokes, [](const Stroke& s) { return s.points.empty(); });
        return plain;
    }

    std::vector<Chain> chains;
    for (const Polyline& line : lines)
        if (!line.points.empty() && selects_line(set.select, line, frame)) chains.push_back(chain_of(line));
    if (st.chain) chains = chain_lines(std::move(chains));
    if (st.split_angle > 0.0f) split_at_angles(chains, st.split_angle);
    if (st.split_length > 0.0f) split_at_length(chains, working(st.split_length));
    if (st.min_length > 0.0f) {
        const float shortest = working(st.min_length);
        std::erase_if(chains, [&](const Chain& c) { return stroke_length(c.points) < shortest; });
    }

    const bool styled = !st.modifiers.empty() || !st.dashes.empty();
    for (Chain& c : chains) {
        for (StrokePoint& q : c.points) {
            q.width = width;
            q.color = st.color;
            q.alpha = st.alpha;
        }
        curvatures(c.points);
        if (styled) resample(c.points, st.sampling * ssaa);
    }
    for (const StrokeModifier& m : st.modifiers) {
        if (m.channel == StrokeModifier::Channel::Function)
            call_function(m.function, chains, st, ssaa);
        else
            for (Chain& c : chains) apply_modifier(m, c.points, width, frame.scene);
    }
    std::vector<float> dashes;
    for (float d : st.dashes) dashes.push_back(working(d));
    for (const Chain& c : chains) {
        const std::vector<StrokePoint>& pts = c.points;
        if (dashes.empty() || pts.size() < 2) {
            out.strokes.push_back(to_stroke(pts, c, st));
            continue;
        }
        const std::vector<float> arc = arc_lengths(pts);
        float s = 0.0f;
        for (size_t k = 0; s < arc.back(); k = (k + 1) % dashes.size()) {
            const float e = std::min(s + dashes[k], arc.back());
            if (k % 2 == 0 && e > s) out.strokes.push_back(to_stroke(sub_stroke(pts, arc, s, e), c, st));
            s = e;
        }
    }
    return out;
}

}  // namespace toonkit
