// Object-space lines (object_lines.h): welded edge adjacency, classification,
// near-plane clipping, visibility against the G-buffer depth, chaining.
//
// The adjacency (welded vertices, each edge with its faces) depends only on
// the mesh's positions and indices, so it is built once per mesh content and
// kept in a process-wide cache keyed on a fingerprint of those arrays: every
// way of editing a mesh (C++, Python) changes the fingerprint, so no edit can
// reuse a stale entry. The per-frame work (points to camera space, faces'
// facing and normals, classification, visibility sampling) runs in parallel
// over fixed blocks whose results are joined in block order, so the output is
// the same for any thread count; chaining is serial.
#include "toonkit/object_lines.h"

#include "toonkit/animation.h"
#include "toonkit/error.h"
#include "toonkit/fingerprint.h"
#include "toonkit/plugin.h"
#include "toonkit/image.h"
#include "toonkit/camera.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <list>
#include <map>
#include <memory>
#include <mutex>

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

// ---------------------------------------------------------------------------
// Mesh topology, cached by content.

// Arrays of a mesh's size, on huge pages where large: first touches of fresh
// 4 KiB pages cost more than the work on them here (scene.h). `MeshArray(n)`
// and `resize(n)` leave the values unset (a filling value still fills): every
// array sized so is written whole before it is read, so zeroing them first
// would be a serial pass over every array of a mesh's first frame.
template <typename T>
using MeshArray = std::vector<T, UninitializedPixelAllocator<T>>;

// A mesh's key in the cache: topology_key (mesh_fingerprint's, which folds in the sizes).
using MeshKey = Fingerprint;

// Per-triangle flags of one view.
constexpr uint8_t kFaceValid = 1;  // has edges and a nonzero camera-space normal
constexpr uint8_t kFaceFront = 2;  // faces the camera

// One instance of a mesh seen from one camera: its welded points in camera
// space and its faces' flags and unit normals (normals only once a crease
// call asked for them). A pure function of the mesh's content and the view,
// so the three kinds of a frame compute it once and share it.
struct ViewGeometry {
    bool valid = false;
    Fingerprint content;  // mesh_fingerprint of the mesh it was computed from
    DMat4 to_camera{1.0};
    bool perspective = true;
    bool has_normals = false;
    MeshArray<DVec3> points;  // welded vertex -> camera space
    MeshArray<uint8_t> face;  // kFaceValid | kFaceFront
    MeshArray<DVec3> normal;  // per triangle, when has_normals (set on valid faces only)

    // A topology can outlive its mesh's positions (a deforming mesh keeps its
    // topology, topology_key): the view is of this content, too.
    bool shows(const DMat4& m, bool persp, const Fingerprint& of) const {
        return valid && persp == perspective && m == to_camera && of == content;
    }
    size_t bytes() const {
        return (points.capacity() + normal.capacity()) * sizeof(DVec3) + face.capacity();
    }
};

// The view geometries of one mesh kept for reuse (their memory too, so a
// frame does not page-fault fresh buffers in). A caller takes one for itself
// and gives it back, so concurrent calls never share one.
class ViewPool {
public:
    std::unique_ptr<ViewGeometry> take(const DMat4& to_camera, bool perspective, const Fingerprint& content) {
        std::lock_guard<std::mutex> lock(m_mutex);
        if (m_views.empty()) return std::make_unique<ViewGeometry>();
        auto it = std::find_if(m_views.begin(), m_views.end(),
                               [&](const auto& v) { return v->shows(to_camera, perspective, content); });
        if (it == m_views.end()) it = m_views.end() - 1;  // the least recently used, to refill
        std::unique_ptr<ViewGeometry> view = std::move(*it);
        m_views.erase(it);
        return view;
    }

    void give_back(std::unique_ptr<ViewGeometry> view) {
        std::lock_guard<std::mutex> lock(m_mutex);
        m_views.insert(m_views.begin(), std::move(view));
        // Keep a few views (several instances of one mesh), at least one.
        size_t bytes = 0, keep = 0;
        while (keep < m_views.size() && keep < kMaxViews && (keep == 0 || bytes + m_views[keep]->bytes() <= kMaxBytes))
            bytes += m_views[keep++]->bytes();
        m_views.erase(m_views.begin() + std::ptrdiff_t(keep), m_views.end());
    }

private:
    static constexpr size_t kMaxViews = 4, kMaxBytes = size_t(128) << 20;
    std::mutex m_mutex;
    std::vector<std::unique_ptr<ViewGeometry>> m_views;  // most recently given back first
};

// A mesh welded by position (bit-identical coordinates are one vertex, so a
// cube with split normals is one closed surface) and its edges, each with the
// triangles that use it.
struct MeshTopology {
    // position -> welded vertex; welded vertices are numbered in the order of
    // their first position, as a map filled in position order would number them
    MeshArray<uint32_t> welded;
    MeshArray<uint32_t> first_position;  // welded vertex -> its first position
    // Edges between welded vertices a < b as (a << 32) | b, ascending; the
    // triangles of edge e are edge_faces[edge_face_begin[e] .. edge_face_begin[e + 1]),
    // ascending. Triangles with an index out of range or two corners welded
    // together have no edges.
    MeshArray<uint64_t> edges;
    MeshArray<uint32_t> edge_face_begin;
    MeshArray<uint32_t> edge_faces;
    // Views of this mesh kept for the next call (not counted in bytes()).
    mutable ViewPool views;

    size_t bytes() const {
        return (welded.size() + first_position.size() + edge_face_begin.size() + edge_faces.size()) *
                   sizeof(uint32_t) +
               edges.size() * sizeof(uint64_t);
    }
};

void weld(const Mesh& mesh, MeshTopology& topology) {
    const size_t n = mesh.positions.size();
    // A position's coordinate bits and its index as one 128-bit number (x, y
    // in `high`, z and the index in `low`): sorting these orders by point,
    // then by index, with one comparison of two words.
    struct Entry {
        uint64_t high, low;
        bool operator<(const Entry& o) const { return high != o.high ? high < o.high : low < o.low; }
        uint32_t position() const { return uint32_t(low); }
    };
    MeshArray<Entry> sorted(n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
            uint32_t bits[3];
            std::memcpy(bits, &mesh.positions[i], sizeof bits);
            sorted[i].high = (uint64_t(bits[0]) << 32) | bits[1];
            sorted[i].low = (uint64_t(bits[2]) << 32) | uint32_t(i);
        }
    });
    // Entries are unique (the index breaks ties), so the order is too.
    tbb::parallel_sort(sorted.begin(), sorted.end());
    auto same_point = [&](size_t i, size_t j) {
        return sorted[i].high == sorted[j].high && (sorted[i].low >> 32) == (sorted[j].low >> 32);
    };
    // Each group of equal points starts with its first position; number the
    // groups by that position.
    MeshArray<uint8_t> is_first(n, 0);
    for (size_t i = 0; i < n; ++i)
        if (i == 0 || !same_point(i, i - 1)) is_first[sorted[i].position()] = 1;
    MeshArray<uint32_t> id_of_first(n, 0);
    uint32_t count = 0;
    for (size_t p = 0; p < n; ++p)
        if (is_first[p]) id_of_first[p] = count++;
    topology.welded.resize(n);
    topology.first_position.resize(count);
    uint32_t id = 0;
    for (size_t i = 0; i < n; ++i) {
        if (i == 0 || !same_point(i, i - 1)) {
            id = id_of_first[sorted[i].position()];
            topology.first_position[id] = sorted[i].position();
        }
        topology.welded[sorted[i].position()] = id;
    }
}

// The welded corners of triangle t, or false when it has no edges.
bool welded_corners(const Mesh& mesh, const MeshArray<uint32_t>& welded, size_t t, uint32_t v[3]) {
    for (int k = 0; k < 3; ++k) {
        const uint32_t index = mesh.indices[3 * t + k];
        if (index >= welded.size()) return false;
        v[k] = welded[index];
    }
    return v[0] != v[1] && v[1] != v[2] && v[2] != v[0];
}

void build_edges(const Mesh& mesh, MeshTopology& topology) {
    const size_t vertices = topology.first_position.size(), triangles = mesh.triangle_count();
    // Half-edges bucketed by their lower vertex (a counting sort, in triangle
    // order), each entry (b << 32) | t; then each bucket sorted by (b, t).
    MeshArray<uint32_t> bucket(vertices + 1, 0);
    for (size_t t = 0; t < triangles; ++t) {
        uint32_t v[3];
        if (!welded_corners(mesh, topology.welded, t, v)) continue;
        for (int k = 0; k < 3; ++k) ++bucket[std::min(v[k], v[(k + 1) % 3]) + 1];
    }
    for (size_t a = 0; a < vertices; ++a) bucket[a + 1] += bucket[a];
    MeshArray<uint64_t> half_edges(bucket[vertices]);
    {
        MeshArray<uint32_t> fill(bucket.begin(), bucket.end() - 1);
        for (size_t t = 0; t < triangles; ++t) {
            uint32_t v[3];
            if (!welded_corners(mesh, topology.welded, t, v)) continue;
            for (int k = 0; k < 3; ++k) {
                const uint32_t a = v[k], b = v[(k + 1) % 3];
                half_edges[fill[std::min(a, b)]++] = (uint64_t(std::max(a, b)) << 32) | uint32_t(t);
            }
        }
    }
    // Sort each bucket and count its edges (runs of one b).
    MeshArray<uint32_t> edge_begin(vertices + 1, 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, vertices), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t a = r.begin(); a != r.end(); ++a) {
            const auto first = half_edges.begin() + bucket[a], last = half_edges.begin() + bucket[a + 1];
            std::sort(first, last);
            uint32_t edges = 0;
            for (auto it = first; it != last; ++it)
                if (it == first || (*it >> 32) != (*(it - 1) >> 32)) ++edges;
            edge_begin[a + 1] = edges;
        }
    });
    for (size_t a = 0; a < vertices; ++a) edge_begin[a + 1] += edge_begin[a];
    const size_t edges = edge_begin[vertices];
    topology.edges.resize(edges);
    topology.edge_face_begin.resize(edges + 1);
    topology.edge_faces.resize(half_edges.size());
    topology.edge_face_begin[edges] = uint32_t(half_edges.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, vertices), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t a = r.begin(); a != r.end(); ++a) {
            uint32_t e = edge_begin[a];
            for (uint32_t i = bucket[a]; i < bucket[a + 1]; ++i) {
                const uint32_t b = uint32_t(half_edges[i] >> 32);
                if (i == bucket[a] || b != uint32_t(half_edges[i - 1] >> 32)) {
                    topology.edges[e] = (uint64_t(a) << 32) | b;
                    topology.edge_face_begin[e] = i;
                    ++e;
                }
                topology.edge_faces[i] = uint32_t(half_edges[i]);
            }
        }
    });
}

std::shared_ptr<const MeshTopology> build_topology(const Mesh& mesh) {
    if (mesh.positions.size() >= (size_t(1) << 32) || mesh.triangle_count() >= (size_t(1) << 32))
        throw Error(located(mesh.name, "object lines", "more than 2^32 - 1 vertices or triangles"));
    auto topology = std::make_shared<MeshTopology>();
    weld(mesh, *topology);
    build_edges(mesh, *topology);
    return topology;
}

// What a mesh's topology is cached under: its content (positions and
// indices); for a mesh a rig deforms, its rest positions and its indices
// instead. Its positions change every frame while its connectivity does not,
// and what welding by position joins at rest (the copies of a vertex at a UV
// or normal seam, which an exporter gives the same skin weights and morph
// displacements) stays joined in every pose: a shot builds its topology once.
MeshKey topology_key(const Scene& scene, uint32_t mesh_index, const Fingerprint& content) {
    if (!scene.rig) return content;
    for (const MeshDeformer& d : scene.rig->deformers) {
        if (d.mesh != mesh_index) continue;
        const Mesh& mesh = scene.meshes[mesh_index];
        if (d.rest_positions.size() != mesh.positions.size()) return content;  // edited since: its own
        Fingerprint h = fingerprint_combine(Fingerprint{0x7265737400000000ull, 0}, mesh.indices.size());  // "rest"
        h = fingerprint_combine(h, fingerprint_bytes(d.rest_positions.data(), d.rest_positions.size() * sizeof(Vec3)));
        return fingerprint_combine(h, fingerprint_bytes(mesh.indices.data(), mesh.indices.size() * sizeof(uint32_t)));
    }
    return content;
}

// Topologies of recently used meshes, least recently used dropped first once
// they hold more than kBudget bytes. A miss builds outside the lock (two
// threads missing the same mesh at once both build; one result is kept), so
// no thread waits on another's build.
class TopologyCache {
public:
    static TopologyCache& global() {
        static TopologyCache cache;
        return cache;
    }

    // The topology of `mesh` under `key` (topology_key), and whether it was
    // there already.
    std::shared_ptr<const MeshTopology> get(const Mesh& mesh, MeshKey key, bool& reused) {
        {
            std::lock_guard<std::mutex> lock(m_mutex);
            if (auto found = find_locked(key)) {
                ++m_stats.hits;
                reused = true;
                return found;
            }
        }
        reused = false;
        std::shared_ptr<const MeshTopology> built = build_topology(mesh);
        std::lock_guard<std::mutex> lock(m_mutex);
        ++m_stats.builds;
        if (auto found = find_locked(key)) return found;
        m_entries.push_front({key, built});
        m_bytes += built->bytes();
        while (m_entries.size() > 1 && m_bytes > kBudget) {
            m_bytes -= m_entries.back().topology->bytes();
            m_entries.pop_back();
        }
        return built;
    }

    ObjectLineCacheStats stats() {
        std::lock_guard<std::mutex> lock(m_mutex);
        ObjectLineCacheStats s = m_stats;
        s.meshes = m_entries.size();
        s.bytes = m_bytes;
        return s;
    }

    void clear() {
        std::lock_guard<std::mutex> lock(m_mutex);
        m_entries.clear();
        m_bytes = 0;
        m_stats = {};
    }

private:
    static constexpr size_t kBudget = size_t(512) << 20;

    struct Entry {
        MeshKey key;
        std::shared_ptr<const MeshTopology> topology;
    };

    std::shared_ptr<const MeshTopology> find_locked(MeshKey key) {
        for (auto it = m_entries.begin(); it != m_entries.end(); ++it)
            if (it->key == key) {
                m_entries.splice(m_entries.begin(), m_entries, it);
                return it->topology;
            }
        return nullptr;
    }

    std::mutex m_mutex;
    std::list<Entry> m_entries;  // most recently used first
    size_t m_bytes = 0;
    ObjectLineCacheStats m_stats;
};

// ---------------------------------------------------------------------------
// Per frame: projection, visibility, chaining.

// A chain node made for one piece's end alone (a near-plane cut or the end of
// a visible run inside an edge); numbered once the pieces are joined.
constexpr uint64_t kFreshNode = ~uint64_t(0);
// Numbers of fresh nodes start here, above every welded vertex's node.
constexpr uint64_t kFreshBase = uint64_t(1) << 62;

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
    PieceCollector(const Plane& z, const CameraProjection& proj, float tolerance, std::vector<Piece>& out)
        : m_z(z), m_proj(proj), m_tolerance(tolerance), m_out(out) {}

    // The camera-space segment c0-c1 between chain nodes n0 and n1.
    void add(DVec3 c0, DVec3 c1, uint64_t n0, uint64_t n1) {
        const double d0 = -c0.z, d1 = -c1.z;
        if (d0 < m_proj.znear() && d1 < m_proj.znear()) return;
        if (d0 < m_proj.znear()) {
            c0 = c0 + (c1 - c0) * ((m_proj.znear() - d0) / (d1 - d0));
            n0 = kFreshNode;
        } else if (d1 < m_proj.znear()) {
            c1 = c0 + (c1 - c0) * ((m_proj.znear() - d0) / (d1 - d0));
            n1 = kFreshNode;
        }
        const Vec2 p0 = m_proj.pixel_through_matrix(c0), p1 = m_proj.pixel_through_matrix(c1);
        const double w0 = m_proj.clip_w(c0), w1 = m_proj.clip_w(c1);
        const double z0 = -c0.z, z1 = -c1.z;
        const float length = glm::length(p1 - p0);
        if (!std::isfinite(length)) return;
        // Two samples per pixel along the whole segment, but only the ones
        // that can land in the image are taken: a segment just in front of
        // the near plane can project millions of pixels long (and 2 x its
        // length past INT_MAX), and samples off the image are hidden anyway,
        // so skipping them leaves every run, and so every piece, as it was.
        const int64_t n = std::max<int64_t>(1, int64_t(std::min(std::ceil(2.0 * double(length)), 0x1p40)));
        double s_lo = 0.0, s_hi = 1.0;
        if (!on_image_range(p0, p1, double(length), s_lo, s_hi)) return;
        const int64_t i_lo = std::max<int64_t>(0, int64_t(std::floor(s_lo * double(n))) - 1);
        const int64_t i_hi = std::min<int64_t>(n, int64_t(std::ceil(s_hi * double(n))) + 1);
        int64_t run_start = -1;
        for (int64_t i = i_lo; i <= i_hi + 1; ++i) {
            const bool visible = i <= i_hi && sample_visible(p0, p1, w0, w1, z0, z1, i, n);
            if (visible && run_start < 0) run_start = i;
            if (!visible && run_start >= 0) {
                const int64_t run_end = i - 1;
                // A run shorter than 2 px that is not the whole edge is the
                // 3x3 test seeing past an occluder's rim (a hidden edge
                // leaving a silhouette corner), not a visible piece.
                const bool whole = run_start == 0 && run_end == n;
                if (run_end > run_start && (whole || run_end - run_start >= 4)) {
                    Piece piece;
                    piece.node[0] = run_start == 0 ? n0 : kFreshNode;
                    piece.node[1] = run_end == n ? n1 : kFreshNode;
                    piece.point[0] = point_at(p0, p1, run_start, n);
                    piece.point[1] = point_at(p0, p1, run_end, n);
                    m_out.push_back(piece);
                }
                run_start = -1;
            }
        }
    }

private:
    // The range [s_lo, s_hi] of the screen parameter s in which mix(p0, p1, s)
    // lies on the image widened by a margin (2 px, plus what float rounding
    // of a long segment's points can move them); false when it is empty.
    bool on_image_range(Vec2 p0, Vec2 p1, double length, double& s_lo, double& s_hi) const {
        const double margin = 2.0 + 1e-5 * length;
        const double lo[2] = {-margin, -margin};
        const double hi[2] = {double(m_z.width()) + margin, double(m_z.height()) + margin};
        for (int axis = 0; axis < 2; ++axis) {
            const double a = p0[axis], d = double(p1[axis]) - a;
            if (d == 0.0) {
                if (a < lo[axis] || a > hi[axis]) return false;
                continue;
            }
            double t0 = (lo[axis] - a) / d, t1 = (hi[axis] - a) / d;
            if (t0 > t1) std::swap(t0, t1);
            s_lo = std::max(s_lo, t0);
            s_hi = std::min(s_hi, t1);
        }
        return s_lo <= s_hi;
    }

    // Sample i of n along p0-p1. In float while i / n keeps sub-pixel
    // precision (n up to 2^20 samples, a segment of half a million pixels);
    // in double for longer ones, where float's i / n would move a point by
    // tens of pixels.
    static Vec2 point_at(Vec2 p0, Vec2 p1, int64_t i, int64_t n) {
        if (n <= (int64_t(1) << 20)) return glm::mix(p0, p1, float(i) / float(n));
        const double s = double(i) / double(n);
        return Vec2(float(double(p0.x) + (double(p1.x) - double(p0.x)) * s),
                    float(double(p0.y) + (double(p1.y) - double(p0.y)) * s));
    }

    bool sample_visible(Vec2 p0, Vec2 p1, double w0, double w1, double z0, double z1, int64_t i, int64_t n) const {
        // Screen-space s to the segment's own parameter t (perspective-correct).
        const double s = double(i) / double(n);
        const double t = s * w0 / ((1.0 - s) * w1 + s * w0);
        const double z = z0 + t * (z1 - z0);
        const Vec2 p = n <= (int64_t(1) << 20) ? glm::mix(p0, p1, float(s)) : point_at(p0, p1, i, n);
        const int x = int(std::floor(p.x)), y = int(std::floor(p.y));
        if (x < 0 || y < 0 || x >= m_z.width() || y >= m_z.height()) return false;
        const float far = farthest_around(m_z, x, y);
        return !(far < INFINITY) || z <= double(far) * (1.0 + m_tolerance);
    }

    const Plane& m_z;
    const CameraProjection& m_proj;
    float m_tolerance;
    std::vector<Piece>& m_out;
};

// Pieces into polylines: walks start at nodes that do not continue a chain
// (degree other than 2), then what is left are closed loops.
std::vector<Polyline> chain(const std::vector<Piece>& pieces, const char* kind) {
    // Piece ends e = 2 * piece + side, grouped by node; a group lists its ends
    // in ascending order (its pieces in piece order).
    const size_t ends = 2 * pieces.size();
    std::vector<std::pair<uint64_t, uint32_t>> by_node(ends);
    for (uint32_t e = 0; e < ends; ++e) by_node[e] = {pieces[e / 2].node[e % 2], e};
    tbb::parallel_sort(by_node.begin(), by_node.end());
    std::vector<uint32_t> group_start(ends), group_size(ends);
    for (size_t i = 0; i < ends;) {
        size_t j = i;
        while (j < ends && by_node[j].first == by_node[i].first) ++j;
        for (size_t k = i; k < j; ++k) {
            group_start[by_node[k].second] = uint32_t(i);
            group_size[by_node[k].second] = uint32_t(j - i);
        }
        i = j;
    }
    auto piece_in_group = [&](uint32_t end, uint32_t k) { return by_node[group_start[end] + k].second / 2; };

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
            const uint32_t end = 2 * piece + uint32_t(side);
            if (group_size[end] != 2) break;
            const uint32_t other = piece_in_group(end, 0) == piece ? piece_in_group(end, 1) : piece_in_group(end, 0);
            if (used[other]) break;
            piece = other;
        }
        out.push_back(std::move(line));
    };
    // Deterministic order: start nodes in piece order.
    for (uint32_t end = 0; end < ends; ++end) {
        if (group_size[end] == 2) continue;
        for (uint32_t k = 0; k < group_size[end]; ++k) {
            const uint32_t piece = piece_in_group(end, k);
            if (!used[piece]) walk(pieces[end / 2].node[end % 2], piece);
        }
    }
    for (uint32_t i = 0; i < pieces.size(); ++i)
        if (!used[i]) walk(pieces[i].node[0], i);
    return out;
}

// Fixed block sizes: work is split the same way for any thread count.
constexpr size_t kFaceBlock = 16384, kEdgeBlock = 4096;

// Triangle t's camera-space normal (not unit; zero when its corners are in
// line), or false when it has no edges.
bool face_normal(const Mesh& mesh, const MeshTopology& topology, const MeshArray<DVec3>& points, bool mirrored,
                 size_t t, DVec3& n, uint32_t& corner) {
    uint32_t v[3];
    if (!welded_corners(mesh, topology.welded, t, v)) return false;
    n = glm::cross(points[v[1]] - points[v[0]], points[v[2]] - points[v[0]]);
    if (mirrored) n = -n;
    corner = v[0];
    return true;
}

// Fills `view` with the instance's points and faces seen through to_camera,
// and the faces' unit normals when asked for (or later, by add_normals).
void compute_view(const Mesh& mesh, const MeshTopology& topology, const DMat4& to_camera, bool perspective,
                  const Fingerprint& content, bool normals, ViewGeometry& view) {
    view.valid = false;
    view.content = content;
    const size_t vertices = topology.first_position.size(), triangles = mesh.triangle_count();
    view.points.resize(vertices);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, vertices), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t v = r.begin(); v != r.end(); ++v)
            view.points[v] = DVec3(to_camera * glm::dvec4(DVec3(mesh.positions[topology.first_position[v]]), 1.0));
    });
    const bool mirrored = glm::determinant(glm::dmat3(to_camera)) < 0.0;
    view.face.resize(triangles);
    view.normal.resize(normals ? triangles : 0);
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, triangles, kFaceBlock),
        [&](const tbb::blocked_range<size_t>& r) {
            for (size_t t = r.begin(); t != r.end(); ++t) {
                DVec3 n;
                uint32_t corner;
                view.face[t] = 0;
                if (!face_normal(mesh, topology, view.points, mirrored, t, n, corner)) continue;
                // len > 0 exactly when |n|^2 > 0; the root only for the normal.
                if (!(glm::dot(n, n) > 0.0)) continue;
                if (normals) view.normal[t] = n / glm::length(n);
                const bool front = perspective ? glm::dot(n, -view.points[corner]) > 0.0 : n.z > 0.0;
                view.face[t] = kFaceValid | (front ? kFaceFront : 0);
            }
        },
        tbb::simple_partitioner());
    view.to_camera = to_camera;
    view.perspective = perspective;
    view.has_normals = normals;
    view.valid = true;
}

// The unit normals of a view computed without them.
void add_normals(const Mesh& mesh, const MeshTopology& topology, ViewGeometry& view) {
    const size_t triangles = mesh.triangle_count();
    const bool mirrored = glm::determinant(glm::dmat3(view.to_camera)) < 0.0;
    view.normal.resize(triangles);
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, triangles, kFaceBlock),
        [&](const tbb::blocked_range<size_t>& r) {
            for (size_t t = r.begin(); t != r.end(); ++t) {
                DVec3 n;
                uint32_t corner;
                if (!(view.face[t] & kFaceValid) || !face_normal(mesh, topology, view.points, mirrored, t, n, corner))
                    continue;
                view.normal[t] = n / glm::length(n);
            }
        },
        tbb::simple_partitioner());
    view.has_normals = true;
}

// One instance's selected, visible pieces (in edge order) into `pieces`.
void instance_pieces(const Mesh& mesh, const Fingerprint& content, const Instance& instance, const MeshTopology& topology,
                     const CameraProjection& proj, const Plane& depth, ObjectEdgeKind kind,
                     const ObjectLineOptions& options, uint64_t node_base, std::vector<Piece>& pieces,
                     ObjectLineStats& counts) {
    const DMat4 to_camera = proj.world_to_camera() * DMat4(instance.object_to_world);
    const double cos_crease = std::cos(M_PI - double(options.crease_angle_deg) * M_PI / 180.0);
    const size_t triangles = mesh.triangle_count();
    const bool need_normals = kind == ObjectEdgeKind::Crease;
    std::unique_ptr<ViewGeometry> view_holder = topology.views.take(to_camera, proj.perspective(), content);
    ViewGeometry& view = *view_holder;
    if (!view.shows(to_camera, proj.perspective(), content))
        compute_view(mesh, topology, to_camera, proj.perspective(), content, need_normals, view);
    else if (need_normals && !view.has_normals)
        add_normals(mesh, topology, view);
    const MeshArray<DVec3>& points = view.points;
    const MeshArray<uint8_t>& face = view.face;
    const MeshArray<DVec3>& normal = view.normal;

    auto material_of = [&](uint32_t t) {
        return mesh.triangle_materials.size() == triangles ? mesh.triangle_materials[t] : instance.material;
    };
    // Classify and sample each block of edges; blocks are joined in order.
    const size_t edges = topology.edges.size(), blocks = (edges + kEdgeBlock - 1) / kEdgeBlock;
    std::vector<std::vector<Piece>> block_pieces(blocks);
    std::vector<ObjectLineStats> block_counts(blocks);
    tbb::parallel_for(size_t(0), blocks, [&](size_t block) {
        PieceCollector collector(depth, proj, options.depth_tolerance, block_pieces[block]);
        ObjectLineStats& c = block_counts[block];
        const size_t last = std::min(edges, (block + 1) * kEdgeBlock);
        for (size_t e = block * kEdgeBlock; e < last; ++e) {
            // The edge's first two faces valid in this frame, and how many there are.
            uint32_t f[2] = {0, 0};
            size_t faces = 0;
            for (uint32_t i = topology.edge_face_begin[e]; i < topology.edge_face_begin[e + 1]; ++i) {
                const uint32_t t = topology.edge_faces[i];
                if (!(face[t] & kFaceValid)) continue;
                if (faces < 2) f[faces] = t;
                ++faces;
            }
            if (faces == 0) continue;
            const uint32_t f0 = f[0], f1 = faces > 1 ? f[1] : f0;
            bool selected = false;
            switch (kind) {
                case ObjectEdgeKind::Silhouette:
                    selected = faces == 2 && (face[f0] & kFaceFront) != (face[f1] & kFaceFront);
                    break;
                case ObjectEdgeKind::Crease:
                    selected = faces == 2 && glm::dot(normal[f0], normal[f1]) < cos_crease;
                    break;
                case ObjectEdgeKind::Border:
                    selected = faces == 1 || (options.material_boundaries && faces == 2 &&
                                              material_of(f0) != material_of(f1));
                    break;
            }
            ++c.edges;
            if (selected) {
                ++c.selected;
                const uint32_t a = uint32_t(topology.edges[e] >> 32), b = uint32_t(topology.edges[e]);
                collector.add(points[a], points[b], node_base + a, node_base + b);
            }
        }
    });
    topology.views.give_back(std::move(view_holder));
    for (size_t block = 0; block < blocks; ++block) {
        counts.edges += block_counts[block].edges;
        counts.selected += block_counts[block].selected;
        pieces.insert(pieces.end(), block_pieces[block].begin(), block_pieces[block].end());
    }
}

}  // namespace

std::vector<Polyline> object_lines(const Scene& scene, const Camera& camera, const GBuffer& gbuffer,
                                   ObjectEdgeKind kind, const ObjectLineOptions& options, ObjectLineStats* stats) {
    if (!gbuffer.has("Z")) throw Error(located("", "object lines", "the G-buffer has no Z channel"));
    const Plane& depth = gbuffer.plane("Z");
    const CameraProjection proj(camera, gbuffer.width(), gbuffer.height());

    std::vector<Piece> pieces;
    ObjectLineStats counts;
    uint64_t node_base = 0;
    // Each mesh's topology looked up once per call, however many instances use it.
    struct MeshEntry {
        std::shared_ptr<const MeshTopology> topology;
        Fingerprint content;
    };
    std::map<uint32_t, MeshEntry> topologies;
    for (const Instance& instance : scene.instances) {
        if (instance.mesh >= scene.meshes.size()) continue;
        const Mesh& mesh = scene.meshes[instance.mesh];
        MeshEntry& entry = topologies[instance.mesh];
        if (!entry.topology) {
            entry.content = mesh_fingerprint(mesh);
            bool reused = false;
            entry.topology =
                TopologyCache::global().get(mesh, topology_key(scene, instance.mesh, entry.content), reused);
            ++(reused ? counts.topologies_reused : counts.topologies_built);
        }
        const MeshTopology* topology = entry.topology.get();
        instance_pieces(mesh, entry.content, instance, *topology, proj, depth, kind, options, node_base, pieces,
                        counts);
        node_base += topology->first_position.size();
    }
    // Each fresh node is one piece's end alone: number it by that end.
    for (size_t i = 0; i < pieces.size(); ++i)
        for (int side = 0; side < 2; ++side)
            if (pieces[i].node[side] == kFreshNode) pieces[i].node[side] = kFreshBase + 2 * i + uint64_t(side);
    counts.segments_visible = pieces.size();
    if (stats) *stats = counts;
    return chain(pieces, to_string(kind));
}

void report_object_lines(PassReport& report, const std::string& kind, const ObjectLineStats& stats) {
    report.count(kind + " edges", int64_t(stats.selected));
    if (stats.topologies_reused) report.count(kind + " topology reused", int64_t(stats.topologies_reused));
    if (stats.topologies_built) report.count(kind + " topology built", int64_t(stats.topologies_built));
}

ObjectLineCacheStats object_line_cache_stats() { return TopologyCache::global().stats(); }

void clear_object_line_cache() { TopologyCache::global().clear(); }

}  // namespace toonkit
