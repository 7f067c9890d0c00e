// mesh.cpp: mesh cleanup (dropping what cannot be rasterized) and
// angle-weighted vertex normals.
#include "toonkit/error.h"
#include "toonkit/image.h"
#include "toonkit/scene.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace toonkit {
namespace {

// A triangle whose height is below this fraction of its longest edge is a line
// for any renderer; its face normal is float noise, and letting it vote on the
// vertex normals (with its corner angle of nearly pi) would tilt them at random.
constexpr float kDegenerateRatio = 1e-6f;

bool is_degenerate(const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 ab = b - a, ac = c - a, bc = c - b;
    const float longest2 = std::max({glm::dot(ab, ab), glm::dot(ac, ac), glm::dot(bc, bc)});
    const float twice_area = glm::length(glm::cross(ab, ac));
    // twice_area / longest is the height on the longest edge.
    return !(twice_area > kDegenerateRatio * longest2);
}

// Angle between two edge vectors, accurate near 0 and pi (acos of a dot is not).
float corner_angle(const Vec3& e1, const Vec3& e2) {
    return std::atan2(glm::length(glm::cross(e1, e2)), glm::dot(e1, e2));
}

// Adds each corner's angle times its face normal into sum[vertex] (zero on
// entry), then normalizes; a vertex with no usable triangle keeps (0, 0, 0).
// With `wanted`, only triangles with a wanted corner are visited (the atan2
// per corner is most of the cost) and only wanted vertices are summed.
//
// Blocks of triangles have their face normals and corner angles computed in
// parallel, then added serially in triangle order, so the sums are the same
// bits for any thread count (serial, the normals were most of a large mesh's
// load).
void angle_weighted_sums(const MeshVector<Vec3>& positions, const MeshVector<uint32_t>& indices,
                         const std::vector<uint8_t>* wanted, Vec3* sum) {
    const size_t n = positions.size(), triangles = indices.size() / 3;
    // A triangle's share: its corners' angle times its face normal, or none.
    struct Share {
        Vec3 corner[3];
        bool used;
    };
    constexpr size_t kBlock = size_t(1) << 15;  // triangles; 1.3 MB of shares, reused
    std::vector<Share> shares(std::min(kBlock, triangles));
    for (size_t first = 0; first < triangles; first += kBlock) {
        const size_t count = std::min(kBlock, triangles - first);
        tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 1024), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t j = r.begin(); j != r.end(); ++j) {
                Share& share = shares[j];
                share.used = false;
                const uint32_t* i = indices.data() + 3 * (first + j);
                if (i[0] >= n || i[1] >= n || i[2] >= n) continue;
                if (wanted && !((*wanted)[i[0]] | (*wanted)[i[1]] | (*wanted)[i[2]])) continue;
                const Vec3 p[3] = {positions[i[0]], positions[i[1]], positions[i[2]]};
                if (!is_finite(p[0]) || !is_finite(p[1]) || !is_finite(p[2])) continue;
                if (is_degenerate(p[0], p[1], p[2])) continue;
                const Vec3 face = glm::normalize(glm::cross(p[1] - p[0], p[2] - p[0]));
                for (int k = 0; k < 3; ++k) {
                    const Vec3& here = p[k];
                    share.corner[k] = corner_angle(p[(k + 1) % 3] - here, p[(k + 2) % 3] - here) * face;
                }
                share.used = true;
            }
        });
        for (size_t j = 0; j < count; ++j) {
            if (!shares[j].used) continue;
            const uint32_t* i = indices.data() + 3 * (first + j);
            for (int k = 0; k < 3; ++k)
                if (!wanted || (*wanted)[i[k]]) sum[i[k]] += shares[j].corner[k];
        }
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1 << 14), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t v = r.begin(); v != r.end(); ++v) {
            const float len = glm::length(sum[v]);
            sum[v] = len > 0.0f && std::isfinite(len) ? sum[v] / len : Vec3(0.0f);
        }
    });
}

// A vertex no kept triangle uses, or whose faces cancel out (two sides of a
// sheet), still needs a unit normal; +Y is as good as any.
Vec3 usable_normal(const Vec3& computed) { return computed == Vec3(0.0f) ? Vec3(0.0f, 1.0f, 0.0f) : computed; }

}  // namespace

MeshVector<Vec3> angle_weighted_normals(const MeshVector<Vec3>& positions, const MeshVector<uint32_t>& indices) {
    MeshVector<Vec3> sum(positions.size(), Vec3(0.0f));
    angle_weighted_sums(positions, indices, nullptr, sum.data());
    return sum;
}

MeshCleanup finalize_mesh(Mesh& mesh) {
    MeshCleanup report;
    const size_t n = mesh.positions.size();
    if (!mesh.normals.empty() && mesh.normals.size() != n)
        throw Error(located(mesh.name, "", std::to_string(mesh.normals.size()) + " normals for " +
                                               std::to_string(n) + " positions"));
    if (!mesh.uvs.empty() && mesh.uvs.size() != n)
        throw Error(located(mesh.name, "", std::to_string(mesh.uvs.size()) + " uvs for " +
                                               std::to_string(n) + " positions"));
    if (mesh.indices.size() % 3 != 0)
        throw Error(located(mesh.name, "", std::to_string(mesh.indices.size()) +
                                               " indices is not a whole number of triangles"));
    const bool per_triangle_materials = !mesh.triangle_materials.empty();
    if (per_triangle_materials && mesh.triangle_materials.size() != mesh.triangle_count())
        throw Error(located(mesh.name, "", std::to_string(mesh.triangle_materials.size()) +
                                               " triangle materials for " +
                                               std::to_string(mesh.triangle_count()) + " triangles"));

    // Compact the triangles in place, keeping the per-triangle materials in step.
    size_t kept = 0;
    for (size_t t = 0; t < mesh.triangle_count(); ++t) {
        const uint32_t a = mesh.indices[3 * t], b = mesh.indices[3 * t + 1], c = mesh.indices[3 * t + 2];
        if (a >= n || b >= n || c >= n) {
            ++report.dropped_out_of_range;
            continue;
        }
        const Vec3 &pa = mesh.positions[a], &pb = mesh.positions[b], &pc = mesh.positions[c];
        if (!is_finite(pa) || !is_finite(pb) || !is_finite(pc) || is_degenerate(pa, pb, pc)) {
            ++report.dropped_degenerate;
            continue;
        }
        mesh.indices[3 * kept] = a;
        mesh.indices[3 * kept + 1] = b;
        mesh.indices[3 * kept + 2] = c;
        if (per_triangle_materials) mesh.triangle_materials[kept] = mesh.triangle_materials[t];
        ++kept;
    }
    mesh.indices.resize(3 * kept);
    if (per_triangle_materials) mesh.triangle_materials.resize(kept);

    if (mesh.normals.empty()) {
        reserve_prefaulted(mesh.normals, n);
        mesh.normals.assign(n, Vec3(0.0f));
        angle_weighted_sums(mesh.positions, mesh.indices, nullptr, mesh.normals.data());
        for (Vec3& normal : mesh.normals) normal = usable_normal(normal);
        report.normals_computed = n;
        return report;
    }
    // Given normals are kept (renormalized when not unit); only the unusable
    // ones are computed, from the triangles around them.
    std::vector<uint8_t> unusable;
    for (size_t v = 0; v < n; ++v) {
        Vec3& normal = mesh.normals[v];
        const float len = glm::length(normal);
        if (!std::isfinite(len) || !(len > 1e-12f)) {
            if (unusable.empty()) unusable.assign(n, 0);
            unusable[v] = 1;
            ++report.normals_repaired;
        } else if (std::abs(len - 1.0f) > 1e-4f) {
            normal /= len;
            ++report.normals_repaired;
        }
    }
    if (!unusable.empty()) {
        MeshVector<Vec3> computed(n, Vec3(0.0f));
        angle_weighted_sums(mesh.positions, mesh.indices, &unusable, computed.data());
        for (size_t v = 0; v < n; ++v)
            if (unusable[v]) mesh.normals[v] = usable_normal(computed[v]);
    }
    return report;
}

}  // namespace toonkit
