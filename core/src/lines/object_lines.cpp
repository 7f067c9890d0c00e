// Object-space lines (object_lines.h): welded edge adjacency, classification,
// intersections, near-plane clipping, visibility against the G-buffer depth,
// quantitative invisibility by rays, chaining.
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
#include "toonkit/raytrace.h"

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
#include <tuple>

namespace toonkit {

const char* to_string(ObjectEdgeKind kind) {
    switch (kind) {
        case ObjectEdgeKind::Silhouette: return "silhouette";
        case ObjectEdgeKind::Crease: return "crease";
        case ObjectEdgeKind::Border: return "border";
        case ObjectEdgeKind::MaterialBoundary: return "material_boundary";
        case ObjectEdgeKind::Intersection: return "intersection";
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

// The welded corners of triangle t, or false when it has no edges. Always
// inlined: the loops over every triangle (build_edges, compute_view) call it.
[[gnu::always_inline]] inline bool welded_corners(const Mesh& mesh, const MeshArray<uint32_t>& welded, size_t t, uint32_t v[3]) {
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

// A straight piece between two chain nodes, with what its line carries
// (lines.h; set by the caller once the collector has made it, but for qi).
struct Piece {
    uint64_t node[2];
    Vec2 point[2];
    Vec3 view[2];  // camera space
    float angle = NAN;
    int32_t instance = -1, instance_b = -1, material = -1, material_b = -1;
    int32_t qi = 0;
    ObjectEdgeKind kind = ObjectEdgeKind::Silhouette;
};

// The triangles a piece lies on (by instance), which its QI rays do not count.
struct OwnFaces {
    uint32_t instance[2];
    uint32_t triangle[2];
    bool owns(const RayHit& h) const {
        return (h.instance == instance[0] && h.triangle == triangle[0]) ||
               (h.instance == instance[1] && h.triangle == triangle[1]);
    }
};

// What a call traces for hidden lines; rays is null when it traces nothing.
struct HiddenLines {
    const RayScene* rays = nullptr;
    DMat4 camera_to_world{1.0};
    int max_qi = 0;
    bool measure = false;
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
    PieceCollector(const Plane& z, const CameraProjection& proj, float tolerance, const HiddenLines& hidden,
                   std::vector<Piece>& out, ObjectLineStats& counts)
        : m_z(z), m_proj(proj), m_tolerance(tolerance), m_hidden(hidden), m_out(out), m_counts(counts) {}

    // The camera-space segment c0-c1 between chain nodes n0 and n1, on the
    // triangles `own`.
    void add(DVec3 c0, DVec3 c1, uint64_t n0, uint64_t n1, const OwnFaces& own) {
        const double d0 = -c0.z, d1 = -c1.z;
        if (d0 < m_proj.znear() && d1 < m_proj.znear()) return;
        if (d0 < m_proj.znear()) {
            c0 = c0 + (c1 - c0) * ((m_proj.znear() - d0) / (d1 - d0));
            n0 = kFreshNode;
        } else if (d1 < m_proj.znear()) {
            c1 = c0 + (c1 - c0) * ((m_proj.znear() - d0) / (d1 - d0));
            n1 = kFreshNode;
        }
        Segment g;
        g.c0 = c0;
        g.c1 = c1;
        g.p0 = m_proj.pixel_through_matrix(c0);
        g.p1 = m_proj.pixel_through_matrix(c1);
        g.w0 = m_proj.clip_w(c0);
        g.w1 = m_proj.clip_w(c1);
        g.z0 = -c0.z;
        g.z1 = -c1.z;
        const float length = glm::length(g.p1 - g.p0);
        if (!std::isfinite(length)) return;
        // Two samples per pixel along the whole segment, but only the ones
        // that can land in the image are taken: a segment just in front of
        // the near plane can project millions of pixels long (and 2 x its
        // length past INT_MAX), and samples off the image are hidden anyway,
        // so skipping them leaves every run, and so every piece, as it was.
        g.n = std::max<int64_t>(1, int64_t(std::min(std::ceil(2.0 * double(length)), 0x1p40)));
        const int64_t n = g.n;
        double s_lo = 0.0, s_hi = 1.0;
        if (!on_image_range(g.p0, g.p1, double(length), s_lo, s_hi)) return;
        const int64_t i_lo = std::max<int64_t>(0, int64_t(std::floor(s_lo * double(n))) - 1);
        const int64_t i_hi = std::min<int64_t>(n, int64_t(std::ceil(s_hi * double(n))) + 1);
        const bool hidden = m_hidden.rays && m_hidden.max_qi > 0, measuring = m_hidden.measure;
        if (hidden) m_runs.clear();
        int64_t run_start = -1;
        for (int64_t i = i_lo; i <= i_hi + 1; ++i) {
            const Sample state = i <= i_hi ? sample_state(g, i) : Sample::Off;
            if (measuring && state != Sample::Off) measure(g, i, state == Sample::Visible, own);
            const bool visible = state == Sample::Visible;
            if (visible && run_start < 0) run_start = i;
            if (!visible && run_start >= 0) {
                const int64_t run_end = i - 1;
                // A run shorter than 2 px that is not the whole edge is the
                // 3x3 test seeing past an occluder's rim (a hidden edge
                // leaving a silhouette corner), not a visible piece.
                const bool whole = run_start == 0 && run_end == n;
                if (run_end > run_start && (whole || run_end - run_start >= 4)) {
                    emit(g, run_start, run_end, run_start == 0 ? n0 : kFreshNode, run_end == n ? n1 : kFreshNode, 0);
                    if (hidden) m_runs.push_back({run_start, run_end});
                }
                run_start = -1;
            }
        }
        if (hidden) hidden_pieces(g, i_lo, i_hi, n0, n1, own);
    }

private:
    struct Segment {
        DVec3 c0, c1;
        Vec2 p0, p1;
        double w0, w1, z0, z1;
        int64_t n;
    };
    enum class Sample { Off, Hidden, Visible };
    // Codes of hidden_pieces' samples other than a QI.
    static constexpr int32_t kNotDrawn = -1, kVisibleRun = -2;

    void emit(const Segment& g, int64_t a, int64_t b, uint64_t n0, uint64_t n1, int32_t qi) {
        Piece piece;
        piece.node[0] = n0;
        piece.node[1] = n1;
        piece.point[0] = point_at(g.p0, g.p1, a, g.n);
        piece.point[1] = point_at(g.p0, g.p1, b, g.n);
        piece.view[0] = Vec3(view_at(g, a));
        piece.view[1] = Vec3(view_at(g, b));
        piece.qi = qi;
        m_out.push_back(piece);
    }

    // The samples on the image outside the kept visible runs, in runs of one
    // QI up to max_qi, each piece reaching the first sample of the run drawn
    // after it, and the last one of a visible run before it: hidden and
    // visible pieces touch.
    void hidden_pieces(const Segment& g, int64_t i_lo, int64_t i_hi, uint64_t n0, uint64_t n1, const OwnFaces& own) {
        m_codes.assign(size_t(i_hi - i_lo + 1), kNotDrawn);
        for (const auto& run : m_runs)
            for (int64_t i = run.first; i <= run.second; ++i) m_codes[size_t(i - i_lo)] = kVisibleRun;
        for (int64_t i = i_lo; i <= i_hi; ++i) {
            int32_t& code = m_codes[size_t(i - i_lo)];
            if (code == kVisibleRun || sample_state(g, i) == Sample::Off) continue;
            // The G-buffer has it hidden (or its visible run was too short):
            // at least one surface covers it.
            const int qi = std::max(1, quantitative_invisibility(view_at(g, i), own, m_hidden.max_qi));
            if (qi <= m_hidden.max_qi) code = qi;
        }
        auto code_at = [&](int64_t i) { return i < i_lo || i > i_hi ? kNotDrawn : m_codes[size_t(i - i_lo)]; };
        for (int64_t a = i_lo; a <= i_hi;) {
            const int32_t qi = code_at(a);
            if (qi <= 0) {
                ++a;
                continue;
            }
            int64_t b = a;
            while (b + 1 <= i_hi && code_at(b + 1) == qi) ++b;
            const int64_t start = code_at(a - 1) == kVisibleRun ? a - 1 : a;
            const int64_t end = code_at(b + 1) != kNotDrawn ? b + 1 : b;
            if (end > start) {
                emit(g, start, end, start == 0 ? n0 : kFreshNode, end == g.n ? n1 : kFreshNode, qi);
                ++m_counts.pieces_hidden;
            }
            a = b + 1;
        }
    }

    // How many surfaces lie between the eye and camera-space point c (more
    // than `limit` counted as limit + 1): object_lines.h says what counts.
    int quantitative_invisibility(const DVec3& c, const OwnFaces& own, int limit) {
        const double depth = -c.z;
        DVec3 origin(0.0), along;
        double t_near, t_far;
        if (m_proj.perspective()) {
            const double distance = glm::length(c);
            along = c / distance;
            t_near = distance * m_proj.znear() / depth;
            t_far = distance / (1.0 + double(m_tolerance));
        } else {
            origin = DVec3(c.x, c.y, -m_proj.znear());
            along = DVec3(0.0, 0.0, -1.0);
            t_near = 0.0;
            t_far = depth / (1.0 + double(m_tolerance)) - m_proj.znear();
        }
        ++m_counts.rays;
        if (!(t_far > t_near)) return 0;
        // Through the camera's transform as points, so t keeps its meaning
        // whatever the transform's scale.
        const DVec3 o = DVec3(m_hidden.camera_to_world * glm::dvec4(origin, 1.0));
        const DVec3 d = DVec3(m_hidden.camera_to_world * glm::dvec4(origin + along, 1.0)) - o;
        m_hidden.rays->hits(Vec3(o), Vec3(d), float(t_near), float(t_far), m_hits);
        int count = 0;
        const RayHit* last = nullptr;
        for (const RayHit& h : m_hits) {
            if (own.owns(h)) continue;
            // Two triangles of one instance at one point: the ray crossed the
            // surface at an edge or a vertex they share.
            if (last && h.instance == last->instance && double(h.t) - double(last->t) <= 1e-5 * double(h.t)) continue;
            last = &h;
            if (++count > limit) break;
        }
        return count;
    }

    void measure(const Segment& g, int64_t i, bool gbuffer_visible, const OwnFaces& own) {
        const bool ray_visible = quantitative_invisibility(view_at(g, i), own, 1) == 0;
        ++(gbuffer_visible ? (ray_visible ? m_counts.qi_both_visible : m_counts.qi_only_gbuffer_visible)
                           : (ray_visible ? m_counts.qi_only_ray_visible : m_counts.qi_both_hidden));
        if (gbuffer_visible && !ray_visible && !centre_visible(g, i)) ++m_counts.qi_only_gbuffer_visible_by_window;
    }

    // The visible test against the sample's own pixel alone, without the 3x3
    // window (which lets an edge on a rim through).
    bool centre_visible(const Segment& g, int64_t i) const {
        const double z = g.z0 + segment_t(g, i) * (g.z1 - g.z0);
        const Vec2 p = point_at(g.p0, g.p1, i, g.n);
        const float centre = m_z.clamped(int(std::floor(p.x)), int(std::floor(p.y)));
        return !(centre < INFINITY) || z <= double(centre) * (1.0 + m_tolerance);
    }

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

    // Screen-space s = i / n to the segment's own parameter (perspective-correct).
    static double segment_t(const Segment& g, int64_t i) {
        const double s = double(i) / double(g.n);
        return s * g.w0 / ((1.0 - s) * g.w1 + s * g.w0);
    }
    static DVec3 view_at(const Segment& g, int64_t i) { return g.c0 + segment_t(g, i) * (g.c1 - g.c0); }

    Sample sample_state(const Segment& g, int64_t i) const {
        const double s = double(i) / double(g.n);
        const double t = s * g.w0 / ((1.0 - s) * g.w1 + s * g.w0);
        const double z = g.z0 + t * (g.z1 - g.z0);
        const Vec2 p = g.n <= (int64_t(1) << 20) ? glm::mix(g.p0, g.p1, float(s)) : point_at(g.p0, g.p1, i, g.n);
        const int x = int(std::floor(p.x)), y = int(std::floor(p.y));
        if (x < 0 || y < 0 || x >= m_z.width() || y >= m_z.height()) return Sample::Off;
        const float far = farthest_around(m_z, x, y);
        return !(far < INFINITY) || z <= double(far) * (1.0 + m_tolerance) ? Sample::Visible : Sample::Hidden;
    }

    const Plane& m_z;
    const CameraProjection& m_proj;
    float m_tolerance;
    const HiddenLines& m_hidden;
    std::vector<Piece>& m_out;
    ObjectLineStats& m_counts;
    // Scratch of one add(), kept for the next.
    std::vector<std::pair<int64_t, int64_t>> m_runs;  // kept visible runs (samples)
    std::vector<int32_t> m_codes;                     // per sample: kNotDrawn, kVisibleRun or its QI
    std::vector<RayHit> m_hits;
};

// The key pieces chain under at a node: they continue each other only with
// the same kind and QI, and for a material boundary the same pair of
// materials, for an intersection the same pair of instances.
struct ChainClass {
    int32_t qi = 0, kind = 0, a = 0, b = 0;
    auto tie() const { return std::tie(qi, kind, a, b); }
};

ChainClass chain_class(const Piece& p) {
    ChainClass c;
    c.qi = p.qi;
    c.kind = int32_t(p.kind);
    if (p.kind == ObjectEdgeKind::MaterialBoundary) {
        c.a = std::min(p.material, p.material_b);
        c.b = std::max(p.material, p.material_b);
    } else if (p.kind == ObjectEdgeKind::Intersection) {
        c.a = p.instance;
        c.b = p.instance_b;
    }
    return c;
}

// Pieces into polylines: walks start at nodes that do not continue a chain
// (degree other than 2), then what is left are closed loops. A node is a
// chain node and a class (ChainClass): pieces of two classes meeting at one
// vertex are each an end there.
std::vector<Polyline> chain(const std::vector<Piece>& pieces) {
    // Each piece's class as a small number, in the classes' order (0 for all
    // when there is one, the common case, so the ends sort as node, end).
    std::vector<uint32_t> class_id(pieces.size(), 0);
    const ChainClass first = pieces.empty() ? ChainClass{} : chain_class(pieces[0]);
    if (std::any_of(pieces.begin(), pieces.end(), [&](const Piece& p) { return chain_class(p).tie() != first.tie(); })) {
        std::vector<ChainClass> classes(pieces.size());
        for (size_t i = 0; i < pieces.size(); ++i) classes[i] = chain_class(pieces[i]);
        auto less = [](const ChainClass& x, const ChainClass& y) { return x.tie() < y.tie(); };
        std::vector<ChainClass> distinct = classes;
        std::sort(distinct.begin(), distinct.end(), less);
        distinct.erase(std::unique(distinct.begin(), distinct.end(),
                                   [](const ChainClass& x, const ChainClass& y) { return x.tie() == y.tie(); }),
                       distinct.end());
        for (size_t i = 0; i < pieces.size(); ++i)
            class_id[i] = uint32_t(std::lower_bound(distinct.begin(), distinct.end(), classes[i], less) - distinct.begin());
    }
    // Piece ends e = 2 * piece + side, grouped by node and class: entries
    // (node, class << 32 | e); a group lists its ends in ascending order (its
    // pieces in piece order).
    const size_t ends = 2 * pieces.size();
    std::vector<std::pair<uint64_t, uint64_t>> by_node(ends);
    for (uint32_t e = 0; e < ends; ++e) by_node[e] = {pieces[e / 2].node[e % 2], (uint64_t(class_id[e / 2]) << 32) | e};
    tbb::parallel_sort(by_node.begin(), by_node.end());
    auto same_group = [&](size_t i, size_t j) {
        return by_node[i].first == by_node[j].first && (by_node[i].second >> 32) == (by_node[j].second >> 32);
    };
    auto end_of = [&](size_t i) { return uint32_t(by_node[i].second); };
    std::vector<uint32_t> group_start(ends), group_size(ends);
    for (size_t i = 0; i < ends;) {
        size_t j = i;
        while (j < ends && same_group(j, i)) ++j;
        for (size_t k = i; k < j; ++k) {
            group_start[end_of(k)] = uint32_t(i);
            group_size[end_of(k)] = uint32_t(j - i);
        }
        i = j;
    }
    auto piece_in_group = [&](uint32_t end, uint32_t k) { return end_of(group_start[end] + k) / 2; };

    std::vector<uint8_t> used(pieces.size(), 0);
    std::vector<Polyline> out;
    auto walk = [&](uint64_t node, uint32_t first) {
        Polyline line;
        uint32_t piece = first;
        const Piece& p = pieces[piece];
        line.kind = to_string(p.kind);
        line.instance = p.instance;
        line.instance_b = p.instance_b;
        line.material = p.material;
        line.material_b = p.material_b;
        line.qi = p.qi;
        const int first_side = p.node[0] == node ? 0 : 1;
        line.points.push_back(p.point[first_side]);
        line.view.push_back(p.view[first_side]);
        line.angle.push_back(p.angle);
        for (;;) {
            used[piece] = 1;
            const Piece& q = pieces[piece];
            const int side = q.node[0] == node ? 1 : 0;
            line.points.push_back(q.point[side]);
            line.view.push_back(q.view[side]);
            line.angle.push_back(q.angle);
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
// line), or false when it has no edges. Always inlined: the loops over every
// triangle (compute_view, add_normals) call it, and a call there costs as
// much as its work.
[[gnu::always_inline]] inline bool face_normal(const Mesh& mesh, const MeshTopology& topology, const MeshArray<DVec3>& points, bool mirrored,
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

// The dihedral angle in degrees between triangles f0 and f1 of a view (180
// flat), from the normals the crease test compares.
float dihedral_deg(const Mesh& mesh, const MeshTopology& topology, const ViewGeometry& view, uint32_t f0,
                   uint32_t f1) {
    const bool mirrored = glm::determinant(glm::dmat3(view.to_camera)) < 0.0;
    DVec3 n0, n1;
    uint32_t corner;
    face_normal(mesh, topology, view.points, mirrored, f0, n0, corner);
    face_normal(mesh, topology, view.points, mirrored, f1, n1, corner);
    const double cosine = std::clamp(glm::dot(n0 / glm::length(n0), n1 / glm::length(n1)), -1.0, 1.0);
    return float(180.0 - std::acos(cosine) * (180.0 / M_PI));
}

// Of an edge a-b's two triangles, the one its line takes its material from:
// the one facing the camera, else the one whose third corner is nearer.
uint32_t nearer_face(const Mesh& mesh, const MeshTopology& topology, const ViewGeometry& view, uint32_t a, uint32_t b,
                     uint32_t f0, uint32_t f1) {
    const bool front0 = view.face[f0] & kFaceFront, front1 = view.face[f1] & kFaceFront;
    if (front0 != front1) return front0 ? f0 : f1;
    auto third_depth = [&](uint32_t t) {
        uint32_t v[3];
        welded_corners(mesh, topology.welded, t, v);
        for (uint32_t c : v)
            if (c != a && c != b) return -view.points[c].z;
        return 0.0;
    };
    return third_depth(f1) < third_depth(f0) ? f1 : f0;
}

// The material of an instance's triangles: the mesh's per triangle, else the
// instance's (decided once, not per edge).
class MaterialOf {
public:
    MaterialOf(const Mesh& mesh, const Instance& instance)
        : m_mesh(mesh), m_instance(int32_t(instance.material)),
          m_per_triangle(mesh.triangle_materials.size() == mesh.triangle_count()) {}
    int32_t operator()(uint32_t t) const { return m_per_triangle ? int32_t(m_mesh.triangle_materials[t]) : m_instance; }

private:
    const Mesh& m_mesh;
    int32_t m_instance;
    bool m_per_triangle;
};

// Adds a block's counters of edges, pieces and rays to a call's.
void accumulate(ObjectLineStats& into, const ObjectLineStats& c) {
    into.edges += c.edges;
    into.selected += c.selected;
    into.pieces_hidden += c.pieces_hidden;
    into.rays += c.rays;
    into.qi_both_visible += c.qi_both_visible;
    into.qi_both_hidden += c.qi_both_hidden;
    into.qi_only_gbuffer_visible += c.qi_only_gbuffer_visible;
    into.qi_only_ray_visible += c.qi_only_ray_visible;
    into.qi_only_gbuffer_visible_by_window += c.qi_only_gbuffer_visible_by_window;
    into.edge_rays += c.edge_rays;
    into.intersection_segments += c.intersection_segments;
}

// One instance's selected pieces (in edge order) into `pieces`.
void instance_pieces(const Mesh& mesh, const Fingerprint& content, uint32_t instance_index, const Instance& instance,
                     const MeshTopology& topology, const CameraProjection& proj, const Plane& depth,
                     ObjectEdgeKind kind, const ObjectLineOptions& options, const HiddenLines& hidden,
                     uint64_t node_base, std::vector<Piece>& pieces, ObjectLineStats& counts) {
    const DMat4 to_camera = proj.world_to_camera() * DMat4(instance.object_to_world);
    const double cos_crease = std::cos(M_PI - double(options.crease_angle_deg) * M_PI / 180.0);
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
    const MaterialOf material_of(mesh, instance);

    // Classify and sample each block of edges; blocks are joined in order.
    const size_t edges = topology.edges.size(), blocks = (edges + kEdgeBlock - 1) / kEdgeBlock;
    std::vector<std::vector<Piece>> block_pieces(blocks);
    std::vector<ObjectLineStats> block_counts(blocks);
    tbb::parallel_for(size_t(0), blocks, [&](size_t block) {
        ObjectLineStats& c = block_counts[block];
        std::vector<Piece>& out = block_pieces[block];
        PieceCollector collector(depth, proj, options.depth_tolerance, hidden, out, c);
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
            ObjectEdgeKind made = kind;
            bool selected = false;
            auto two_materials = [&] {
                return faces == 2 && material_of(f0) != material_of(f1);
            };
            switch (kind) {
                case ObjectEdgeKind::Silhouette:
                    selected = faces == 2 && (face[f0] & kFaceFront) != (face[f1] & kFaceFront);
                    break;
                case ObjectEdgeKind::Crease:
                    selected = faces == 2 && glm::dot(normal[f0], normal[f1]) < cos_crease;
                    break;
                case ObjectEdgeKind::Border:
                    selected = faces == 1 || (options.material_boundaries && two_materials());
                    if (faces != 1) made = ObjectEdgeKind::MaterialBoundary;
                    break;
                case ObjectEdgeKind::MaterialBoundary:
                    selected = two_materials();
                    break;
                case ObjectEdgeKind::Intersection:
                    break;
            }
            ++c.edges;
            if (!selected) continue;
            ++c.selected;
            const uint32_t a = uint32_t(topology.edges[e] >> 32), b = uint32_t(topology.edges[e]);
            const size_t before = out.size();
            collector.add(points[a], points[b], node_base + a, node_base + b,
                          OwnFaces{{instance_index, instance_index}, {f0, f1}});
            if (out.size() == before) continue;
            // What the edge's pieces carry, for the few edges that made any.
            const float angle = faces == 2 ? dihedral_deg(mesh, topology, view, f0, f1) : NAN;
            const uint32_t near = faces == 2 ? nearer_face(mesh, topology, view, a, b, f0, f1) : f0;
            const int32_t material = material_of(near);
            const int32_t material_b = made == ObjectEdgeKind::MaterialBoundary ? material_of(near == f0 ? f1 : f0) : -1;
            for (size_t k = before; k < out.size(); ++k) {
                out[k].kind = made;
                out[k].angle = angle;
                out[k].instance = int32_t(instance_index);
                out[k].material = material;
                out[k].material_b = material_b;
            }
        }
    });
    topology.views.give_back(std::move(view_holder));
    for (size_t block = 0; block < blocks; ++block) {
        accumulate(counts, block_counts[block]);
        pieces.insert(pieces.end(), block_pieces[block].begin(), block_pieces[block].end());
    }
}

// A point where welded edge `edge` of instance `instance` crosses triangle
// `triangle` of instance `other`: a node of the intersection lines.
struct CrossingNode {
    uint32_t instance, edge, other, triangle;
    DVec3 point;  // world space
};

// One triangle of one instance.
struct SurfaceFace {
    uint32_t instance, triangle;
    auto tie() const { return std::tie(instance, triangle); }
};

// What of an edge's ends its trace leaves out (a fraction of its length):
// the triangles around its two vertices, which it touches there (at t = 0
// exactly, at t = 1 within float rounding) and would otherwise each be
// reported and dropped; a surface that crosses within this of a vertex is
// missed.
constexpr float kEdgeEnds = 1e-5f;

// The scene's intersection lines as pieces: every welded edge traced through
// `rays` (object_lines.h says how they are made).
void intersection_pieces(const Scene& scene, const std::vector<const MeshTopology*>& topology_of,
                         const CameraProjection& proj, const Plane& depth, const ObjectLineOptions& options,
                         const HiddenLines& hidden, const RayScene& rays, std::vector<Piece>& pieces,
                         ObjectLineStats& counts) {
    const size_t instances = scene.instances.size();
    // Welded vertices in world space, in float as the ray-query structure has
    // its triangles.
    std::vector<MeshArray<Vec3>> world(instances);
    for (size_t i = 0; i < instances; ++i) {
        const MeshTopology* topology = topology_of[i];
        if (!topology) continue;
        const Instance& instance = scene.instances[i];
        const Mesh& mesh = scene.meshes[instance.mesh];
        world[i].resize(topology->first_position.size());
        tbb::parallel_for(tbb::blocked_range<size_t>(0, world[i].size()), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t v = r.begin(); v != r.end(); ++v)
                world[i][v] = Vec3(instance.object_to_world * Vec4(mesh.positions[topology->first_position[v]], 1.0f));
        });
    }
    auto corners = [&](uint32_t i, uint32_t t, uint32_t v[3]) {
        return welded_corners(scene.meshes[scene.instances[i].mesh], topology_of[i]->welded, t, v);
    };
    auto shares_vertex = [&](uint32_t i, uint32_t t, uint32_t u) {
        uint32_t a[3], b[3];
        if (!corners(i, t, a) || !corners(i, u, b)) return true;
        for (uint32_t x : a)
            for (uint32_t y : b)
                if (x == y) return true;
        return false;
    };

    // Nodes: each instance's edges in fixed blocks, joined in order.
    struct Task {
        uint32_t instance;
        size_t first, last;
    };
    std::vector<Task> tasks;
    for (uint32_t i = 0; i < instances; ++i)
        if (topology_of[i])
            for (size_t e = 0; e < topology_of[i]->edges.size(); e += kEdgeBlock)
                tasks.push_back({i, e, std::min(topology_of[i]->edges.size(), e + kEdgeBlock)});
    std::vector<std::vector<CrossingNode>> task_nodes(tasks.size());
    tbb::parallel_for(size_t(0), tasks.size(), [&](size_t k) {
        const Task& task = tasks[k];
        const MeshTopology& topology = *topology_of[task.instance];
        std::vector<RayHit> hits;
        for (size_t e = task.first; e < task.last; ++e) {
            const uint32_t a = uint32_t(topology.edges[e] >> 32), b = uint32_t(topology.edges[e]);
            const Vec3 pa = world[task.instance][a], pb = world[task.instance][b];
            rays.hits(pa, pb - pa, kEdgeEnds, 1.0f - kEdgeEnds, hits);
            for (const RayHit& h : hits) {
                if (h.instance >= instances || !topology_of[h.instance]) continue;
                uint32_t v[3];
                if (!corners(h.instance, h.triangle, v)) continue;
                // A triangle at the edge's own end (sharing a vertex with it)
                // is touched, not crossed.
                if (h.instance == task.instance && (v[0] == a || v[1] == a || v[2] == a || v[0] == b ||
                                                    v[1] == b || v[2] == b))
                    continue;
                // The crossing again in double, from the triangle's plane, so
                // both segments that share the node use one point.
                const DVec3 q0(world[h.instance][v[0]]), q1(world[h.instance][v[1]]), q2(world[h.instance][v[2]]);
                const DVec3 n = glm::cross(q1 - q0, q2 - q0), p0(pa), d = DVec3(pb) - p0;
                const double denominator = glm::dot(n, d);
                const double t = denominator != 0.0 ? std::clamp(glm::dot(n, q0 - p0) / denominator, 0.0, 1.0)
                                                    : double(h.t);
                task_nodes[k].push_back({task.instance, uint32_t(e), h.instance, h.triangle, p0 + t * d});
            }
        }
    });
    std::vector<CrossingNode> nodes;
    for (const auto& n : task_nodes) nodes.insert(nodes.end(), n.begin(), n.end());
    for (uint32_t i = 0; i < instances; ++i)
        if (topology_of[i]) counts.edge_rays += topology_of[i]->edges.size();

    // A pair of crossing triangles has its two nodes: the points where an
    // edge of either crosses the other. Entries (pair, node), sorted.
    struct Entry {
        SurfaceFace first, second;
        uint32_t node;
        auto tie() const { return std::tie(first.instance, first.triangle, second.instance, second.triangle, node); }
        bool operator<(const Entry& o) const { return tie() < o.tie(); }
        bool same_pair(const Entry& o) const {
            return first.tie() == o.first.tie() && second.tie() == o.second.tie();
        }
    };
    std::vector<Entry> entries;
    for (uint32_t k = 0; k < nodes.size(); ++k) {
        const CrossingNode& node = nodes[k];
        const MeshTopology& topology = *topology_of[node.instance];
        for (uint32_t f = topology.edge_face_begin[node.edge]; f < topology.edge_face_begin[node.edge + 1]; ++f) {
            const uint32_t face = topology.edge_faces[f];
            if (node.instance == node.other && shares_vertex(node.instance, face, node.triangle)) continue;
            SurfaceFace x{node.instance, face}, y{node.other, node.triangle};
            if (y.tie() < x.tie()) std::swap(x, y);
            entries.push_back({x, y, k});
        }
    }
    tbb::parallel_sort(entries.begin(), entries.end());
    std::vector<std::pair<size_t, size_t>> segments;  // entries of each pair with exactly two nodes
    for (size_t i = 0; i < entries.size();) {
        size_t j = i;
        while (j < entries.size() && entries[j].same_pair(entries[i])) ++j;
        if (j - i == 2) segments.emplace_back(i, i + 1);
        i = j;
    }
    counts.intersection_segments += segments.size();
    counts.selected += segments.size();

    // Segments to pieces in fixed blocks, joined in order.
    const size_t blocks = (segments.size() + kEdgeBlock - 1) / kEdgeBlock;
    std::vector<std::vector<Piece>> block_pieces(blocks);
    std::vector<ObjectLineStats> block_counts(blocks);
    tbb::parallel_for(size_t(0), blocks, [&](size_t block) {
        std::vector<Piece>& out = block_pieces[block];
        PieceCollector collector(depth, proj, options.depth_tolerance, hidden, out, block_counts[block]);
        const size_t last = std::min(segments.size(), (block + 1) * kEdgeBlock);
        for (size_t s = block * kEdgeBlock; s < last; ++s) {
            const Entry& e0 = entries[segments[s].first];
            const Entry& e1 = entries[segments[s].second];
            const size_t before = out.size();
            collector.add(proj.to_camera(nodes[e0.node].point), proj.to_camera(nodes[e1.node].point), e0.node,
                          e1.node, OwnFaces{{e0.first.instance, e0.second.instance}, {e0.first.triangle, e0.second.triangle}});
            const Instance& instance = scene.instances[e0.first.instance];
            const int32_t material = MaterialOf(scene.meshes[instance.mesh], instance)(e0.first.triangle);
            for (size_t k = before; k < out.size(); ++k) {
                out[k].kind = ObjectEdgeKind::Intersection;
                out[k].instance = int32_t(e0.first.instance);
                out[k].instance_b = int32_t(e0.second.instance);
                out[k].material = material;
            }
        }
    });
    for (size_t block = 0; block < blocks; ++block) {
        accumulate(counts, block_counts[block]);
        pieces.insert(pieces.end(), block_pieces[block].begin(), block_pieces[block].end());
    }
}

}  // namespace

std::vector<Polyline> object_lines(const Scene& scene, const Camera& camera, const GBuffer& gbuffer,
                                   ObjectEdgeKind kind, const ObjectLineOptions& options, ObjectLineStats* stats) {
    if (!gbuffer.has("Z")) throw Error(located("", "object lines", "the G-buffer has no Z channel"));
    const Plane& depth = gbuffer.plane("Z");
    const CameraProjection proj(camera, gbuffer.width(), gbuffer.height());

    // The ray-query structure, only for what traces rays.
    const bool traces_qi = options.max_qi > 0 || options.measure_qi;
    std::shared_ptr<const RayScene> rays;
    if (traces_qi || kind == ObjectEdgeKind::Intersection) {
        RaySceneCache::Outcome outcome;
        RayPartCounts parts;
        rays = RaySceneCache::global().get(scene, outcome, parts);
    }
    HiddenLines hidden;
    if (traces_qi) {
        hidden.rays = rays.get();
        hidden.camera_to_world = glm::inverse(proj.world_to_camera());
        hidden.max_qi = std::max(0, options.max_qi);
        hidden.measure = options.measure_qi;
    }

    std::vector<Piece> pieces;
    ObjectLineStats counts;
    uint64_t node_base = 0;
    // Each mesh's topology looked up once per call, however many instances use it.
    struct MeshEntry {
        std::shared_ptr<const MeshTopology> topology;
        Fingerprint content;
    };
    std::map<uint32_t, MeshEntry> topologies;
    std::vector<const MeshTopology*> topology_of(scene.instances.size(), nullptr);
    for (uint32_t i = 0; i < scene.instances.size(); ++i) {
        const Instance& instance = scene.instances[i];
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
        topology_of[i] = topology;
        if (kind == ObjectEdgeKind::Intersection) continue;
        instance_pieces(mesh, entry.content, i, instance, *topology, proj, depth, kind, options, hidden, node_base,
                        pieces, counts);
        node_base += topology->first_position.size();
    }
    if (kind == ObjectEdgeKind::Intersection)
        intersection_pieces(scene, topology_of, proj, depth, options, hidden, *rays, pieces, counts);
    // Each fresh node is one piece's end alone: number it by that end.
    for (size_t i = 0; i < pieces.size(); ++i)
        for (int side = 0; side < 2; ++side)
            if (pieces[i].node[side] == kFreshNode) pieces[i].node[side] = kFreshBase + 2 * i + uint64_t(side);
    counts.segments_visible = pieces.size() - counts.pieces_hidden;
    if (stats) *stats = counts;
    return chain(pieces);
}

void report_object_lines(PassReport& report, const std::string& kind, const ObjectLineStats& stats) {
    report.count(kind + " edges", int64_t(stats.selected));
    if (stats.topologies_reused) report.count(kind + " topology reused", int64_t(stats.topologies_reused));
    if (stats.topologies_built) report.count(kind + " topology built", int64_t(stats.topologies_built));
    if (stats.pieces_hidden) report.count(kind + " hidden pieces", int64_t(stats.pieces_hidden));
    if (stats.rays) report.count(kind + " qi rays", int64_t(stats.rays));
}

void object_line_pass(const RenderContext& ctx, ObjectEdgeKind kind, ObjectLineOptions options,
                      std::vector<Polyline>& out) {
    options.max_qi = ctx.max_qi;
    ObjectLineStats stats;
    out = object_lines(ctx.scene, ctx.camera, ctx.frame.gbuffer(), kind, options, &stats);
    if (ctx.report) report_object_lines(*ctx.report, to_string(kind), stats);
}

ObjectLineCacheStats object_line_cache_stats() { return TopologyCache::global().stats(); }

void clear_object_line_cache() { TopologyCache::global().clear(); }

}  // namespace toonkit
