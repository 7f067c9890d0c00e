// Object-space lines (object_lines.h): welded edge adjacency, classification,
// near-plane clipping, visibility against the G-buffer depth, chaining.
#include "toonkit/object_lines.h"

#include "toonkit/error.h"
#include "toonkit/raster.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <unordered_map>

namespace toonkit {

const char* to_string(ObjectEdgeKind kind) {
    switch (kind) {
        case ObjectEdgeKind::Silhouette: return "silhouette";
        case ObjectEdgeKind::Crease: return "crease";
        case ObjectEdgeKind::Border: return "border";
    }
    return "?";
}

namespace {

// Camera space to working pixels, as the rasterizer maps them.
struct Projector {
    bool perspective = true;
    double sx = 1, sy = 1, znear = 0.01;
    int width = 0, height = 0;

    double w(const DVec3& c) const { return perspective ? -c.z : 1.0; }
    Vec2 pixel(const DVec3& c) const {
        const double ww = w(c);
        return Vec2(float((c.x * sx / ww + 1.0) * 0.5 * width), float((1.0 - c.y * sy / ww) * 0.5 * height));
    }
};

struct PositionKey {
    uint32_t bits[3];
    bool operator==(const PositionKey& o) const { return std::memcmp(bits, o.bits, sizeof bits) == 0; }
};
struct PositionHash {
    size_t operator()(const PositionKey& k) const {
        uint64_t h = 1469598103934665603ull;
        for (uint32_t b : k.bits) h = (h ^ b) * 1099511628211ull;
        return size_t(h);
    }
};

// A visible straight piece between two chain nodes.
struct Piece {
    uint64_t node[2];
    Vec2 point[2];
};

// The 3x3 farthest depth around pixel (x, y), clamped to the image.
float farthest_around(const Plane& z, int x, int y) {
    float far = 0.0f;
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) far = std::max(far, z.clamped(x + dx, y + dy));
    return far;
}

class PieceCollector {
public:
    PieceCollector(const Plane& z, const Projector& proj, float tolerance, std::vector<Piece>& out)
        : m_z(z), m_proj(proj), m_tolerance(tolerance), m_out(out) {}

    uint64_t fresh_node() { return m_next_fresh++; }

    // The camera-space segment c0-c1 between chain nodes n0 and n1.
    void add(DVec3 c0, DVec3 c1, uint64_t n0, uint64_t n1) {
        const double d0 = -c0.z, d1 = -c1.z;
        if (d0 < m_proj.znear && d1 < m_proj.znear) return;
        if (d0 < m_proj.znear) {
            c0 = c0 + (c1 - c0) * ((m_proj.znear - d0) / (d1 - d0));
            n0 = fresh_node();
        } else if (d1 < m_proj.znear) {
            c1 = c0 + (c1 - c0) * ((m_proj.znear - d0) / (d1 - d0));
            n1 = fresh_node();
        }
        const Vec2 p0 = m_proj.pixel(c0), p1 = m_proj.pixel(c1);
        const double w0 = m_proj.w(c0), w1 = m_proj.w(c1);
        const double z0 = -c0.z, z1 = -c1.z;
        const float length = glm::length(p1 - p0);
        if (!std::isfinite(length)) return;
        const int n = std::max(1, int(std::ceil(2.0f * length)));
        int run_start = -1;
        for (int i = 0; i <= n + 1; ++i) {
            const bool visible = i <= n && sample_visible(p0, p1, w0, w1, z0, z1, double(i) / n);
            if (visible && run_start < 0) run_start = i;
            if (!visible && run_start >= 0) {
                const int run_end = i - 1;
                // A run shorter than 2 px that is not the whole edge is the
                // 3x3 test seeing past an occluder's rim (a hidden edge
                // leaving a silhouette corner), not a visible piece.
                const bool whole = run_start == 0 && run_end == n;
                if (run_end > run_start && (whole || run_end - run_start >= 4)) {
                    Piece piece;
                    piece.node[0] = run_start == 0 ? n0 : fresh_node();
                    piece.node[1] = run_end == n ? n1 : fresh_node();
                    piece.point[0] = glm::mix(p0, p1, float(run_start) / n);
                    piece.point[1] = glm::mix(p0, p1, float(run_end) / n);
                    m_out.push_back(piece);
                }
                run_start = -1;
            }
        }
    }

private:
    bool sample_visible(Vec2 p0, Vec2 p1, double w0, double w1, double z0, double z1, double s) const {
        // Screen-space s to the segment's own parameter t (perspective-correct).
        const double t = s * w0 / ((1.0 - s) * w1 + s * w0);
        const double z = z0 + t * (z1 - z0);
        const Vec2 p = glm::mix(p0, p1, float(s));
        const int x = int(std::floor(p.x)), y = int(std::floor(p.y));
        if (x < 0 || y < 0 || x >= m_z.width() || y >= m_z.height()) return false;
        const float far = farthest_around(m_z, x, y);
        return !(far < INFINITY) || z <= double(far) * (1.0 + m_tolerance);
    }

    const Plane& m_z;
    const Projector& m_proj;
    float m_tolerance;
    std::vector<Piece>& m_out;
    uint64_t m_next_fresh = uint64_t(1) << 62;  // above every vertex node
};

// Pieces into polylines: walks start at nodes that do not continue a chain
// (degree other than 2), then what is left are closed loops.
std::vector<Polyline> chain(const std::vector<Piece>& pieces, const char* kind) {
    std::unordered_map<uint64_t, std::vector<uint32_t>> at;
    for (uint32_t i = 0; i < pieces.size(); ++i) {
        at[pieces[i].node[0]].push_back(i);
        at[pieces[i].node[1]].push_back(i);
    }
    std::vector<uint8_t> used(pieces.size(), 0);
    std::vector<Polyline> out;
    auto walk = [&](uint64_t node, uint32_t first) {
        Polyline line;
        line.kind = kind;
        uint32_t piece = first;
        const Piece& p = pieces[piece];
        line.points.push_back(p.node[0] == node ? p.point[0] : p.point[1]);
        for (;;) {
            used[piece] = 1;
            const Piece& q = pieces[piece];
            const int side = q.node[0] == node ? 1 : 0;
            line.points.push_back(q.point[side]);
            node = q.node[side];
            const std::vector<uint32_t>& next = at[node];
            if (next.size() != 2) break;
            const uint32_t other = next[0] == piece ? next[1] : next[0];
            if (used[other]) break;
            piece = other;
        }
        out.push_back(std::move(line));
    };
    // Deterministic order: start nodes in piece order.
    for (uint32_t i = 0; i < pieces.size(); ++i)
        for (int side = 0; side < 2; ++side) {
            const uint64_t node = pieces[i].node[side];
            if (at[node].size() == 2) continue;
            for (uint32_t piece : at[node])
                if (!used[piece]) walk(node, piece);
        }
    for (uint32_t i = 0; i < pieces.size(); ++i)
        if (!used[i]) walk(pieces[i].node[0], i);
    return out;
}

}  // namespace

std::vector<Polyline> object_lines(const Scene& scene, const Camera& camera, const GBuffer& gbuffer,
                                   ObjectEdgeKind kind, const ObjectLineOptions& options, ObjectLineStats* stats) {
    if (!gbuffer.has("Z")) throw Error(located("", "object lines", "the G-buffer has no Z channel"));
    const Plane& depth = gbuffer.plane("Z");
    Projector proj;
    proj.perspective = camera.type == Camera::Type::Perspective;
    proj.width = gbuffer.width();
    proj.height = gbuffer.height();
    const Mat4 projection = projection_matrix(camera, float(proj.width) / float(proj.height));
    proj.sx = projection[0][0];
    proj.sy = projection[1][1];
    proj.znear = camera.znear;
    const double cos_crease = std::cos(M_PI - double(options.crease_angle_deg) * M_PI / 180.0);
    const DMat4 world_to_camera = glm::inverse(DMat4(camera.camera_to_world));

    std::vector<Piece> pieces;
    PieceCollector collector(depth, proj, options.depth_tolerance, pieces);
    ObjectLineStats counts;
    uint64_t node_base = 0;
    for (const Instance& instance : scene.instances) {
        if (instance.mesh >= scene.meshes.size()) continue;
        const Mesh& mesh = scene.meshes[instance.mesh];
        const DMat4 to_camera = world_to_camera * DMat4(instance.object_to_world);
        const bool mirrored = glm::determinant(glm::dmat3(to_camera)) < 0.0;

        // Weld by object-space position.
        std::unordered_map<PositionKey, uint32_t, PositionHash> weld;
        std::vector<uint32_t> welded(mesh.positions.size());
        std::vector<DVec3> points;
        for (size_t i = 0; i < mesh.positions.size(); ++i) {
            PositionKey key;
            std::memcpy(key.bits, &mesh.positions[i], sizeof key.bits);
            auto [it, fresh] = weld.try_emplace(key, uint32_t(points.size()));
            if (fresh) points.push_back(DVec3(to_camera * glm::dvec4(DVec3(mesh.positions[i]), 1.0)));
            welded[i] = it->second;
        }

        // Faces: camera-space normal and facing; half-edges sorted by edge.
        const size_t triangles = mesh.triangle_count();
        std::vector<DVec3> normal(triangles);
        std::vector<uint8_t> front(triangles);
        std::vector<std::pair<uint64_t, uint32_t>> half_edges;
        half_edges.reserve(triangles * 3);
        for (size_t t = 0; t < triangles; ++t) {
            uint32_t v[3];
            bool ok = true;
            for (int k = 0; k < 3; ++k) {
                const uint32_t index = mesh.indices[3 * t + k];
                ok = ok && index < welded.size();
                v[k] = ok ? welded[index] : 0;
            }
            if (!ok || v[0] == v[1] || v[1] == v[2] || v[2] == v[0]) continue;
            DVec3 n = glm::cross(points[v[1]] - points[v[0]], points[v[2]] - points[v[0]]);
            if (mirrored) n = -n;
            const double len = glm::length(n);
            if (!(len > 0.0)) continue;
            normal[t] = n / len;
            front[t] = proj.perspective ? glm::dot(n, -points[v[0]]) > 0.0 : n.z > 0.0;
            for (int k = 0; k < 3; ++k) {
                const uint32_t a = v[k], b = v[(k + 1) % 3];
                half_edges.push_back({(uint64_t(std::min(a, b)) << 32) | std::max(a, b), uint32_t(t)});
            }
        }
        std::sort(half_edges.begin(), half_edges.end());
        auto material_of = [&](uint32_t t) {
            return mesh.triangle_materials.size() == triangles ? mesh.triangle_materials[t] : instance.material;
        };
        for (size_t i = 0; i < half_edges.size();) {
            size_t j = i;
            while (j < half_edges.size() && half_edges[j].first == half_edges[i].first) ++j;
            const size_t faces = j - i;
            const uint32_t f0 = half_edges[i].second, f1 = faces > 1 ? half_edges[i + 1].second : f0;
            bool selected = false;
            switch (kind) {
                case ObjectEdgeKind::Silhouette: selected = faces == 2 && front[f0] != front[f1]; break;
                case ObjectEdgeKind::Crease:
                    selected = faces == 2 && glm::dot(normal[f0], normal[f1]) < cos_crease;
                    break;
                case ObjectEdgeKind::Border:
                    selected = faces == 1 || (options.material_boundaries && faces == 2 &&
                                              material_of(f0) != material_of(f1));
                    break;
            }
            ++counts.edges;
            if (selected) {
                ++counts.selected;
                const uint32_t a = uint32_t(half_edges[i].first >> 32), b = uint32_t(half_edges[i].first);
                collector.add(points[a], points[b], node_base + a, node_base + b);
            }
            i = j;
        }
        node_base += points.size();
    }
    counts.segments_visible = pieces.size();
    if (stats) *stats = counts;
    return chain(pieces, to_string(kind));
}

}  // namespace toonkit
