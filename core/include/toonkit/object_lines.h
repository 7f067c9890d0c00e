// toonkit/object_lines.h: object-space lines (the edges Blender's Freestyle
// draws), shared by the silhouette, crease and border plugins.
//
// Each instance's mesh is welded by position (a cube with split normals is
// still one closed surface) and its edges are classified in camera space:
//   silhouette  an edge of two faces, one front-facing and one back-facing
//               from the camera (the eye point; the view axis when
//               orthographic);
//   crease      an edge of two faces meeting at a dihedral angle below
//               `crease_angle_deg` (180 is flat; Freestyle's default 134.43,
//               so a cube's 90-degree edges are creases);
//   border      an edge of one face (an open mesh's rim), and, with
//               `material_boundaries`, an edge between faces of two materials.
// Selected edges are clipped to the near plane, projected to working pixels,
// and kept where visible: the edge is sampled every half pixel and a sample
// is visible when its view depth z satisfies
//     z <= (1 + depth_tolerance) * max(Z over the 3x3 pixels around it),
// the farthest G-buffer depth nearby, so an edge on a silhouette (background
// or a farther surface next to it) and an edge in a concave crease (where the
// faces around it come nearer by their slope) are not dashed; the tolerance
// is relative, so it does not depend on the scene's scale. Visible runs
// shorter than 2 px that are not a whole edge are dropped (the 3x3 test sees
// past an occluder's rim for about a pixel). Visible runs are chained
// into polylines through shared (welded) vertices.
//
// The welded edge adjacency of a mesh is built once and kept in a process-wide
// cache keyed on a fingerprint of the mesh's positions and indices, so later
// frames and the other kinds reuse it and an edited mesh is rebuilt; a mesh a
// rig deforms (skin, morph targets) is keyed on its rest positions and
// indices, so a shot builds its topology once although its positions move.
// Calls may run concurrently; the output is the same for any thread count.
#pragma once

#include "toonkit/gbuffer.h"
#include "toonkit/lines.h"
#include "toonkit/scene.h"

#include <string>
#include <vector>

namespace toonkit {

enum class ObjectEdgeKind { Silhouette, Crease, Border };
const char* to_string(ObjectEdgeKind kind);  // "silhouette", "crease", "border"

struct ObjectLineOptions {
    float crease_angle_deg = 134.43f;
    bool material_boundaries = true;
    float depth_tolerance = 0.01f;
};

struct ObjectLineStats {
    size_t edges = 0;          // welded edges of all instances
    size_t selected = 0;       // of the kind asked for
    size_t segments_visible = 0;  // visible runs before chaining
    // Meshes whose welded topology came from the cache (an earlier frame, or
    // another kind of this one) and those whose topology was built.
    size_t topologies_reused = 0, topologies_built = 0;
};

// Polylines in working pixel coordinates of `gbuffer` (its Z is the depth
// test). Throws toonkit::Error when the G-buffer has no Z.
std::vector<Polyline> object_lines(const Scene& scene, const Camera& camera, const GBuffer& gbuffer,
                                   ObjectEdgeKind kind, const ObjectLineOptions& options,
                                   ObjectLineStats* stats = nullptr);

class PassReport;
// A line plugin's counters for --stats: "<kind> edges" (selected), and
// "<kind> topology reused" / "<kind> topology built" (meshes).
void report_object_lines(PassReport& report, const std::string& kind, const ObjectLineStats& stats);

// The topology cache, for tests and diagnostics.
struct ObjectLineCacheStats {
    size_t builds = 0;  // topologies built (misses) since the last clear
    size_t hits = 0;    // lookups that reused one
    size_t meshes = 0;  // topologies held now
    size_t bytes = 0;   // their size
};
ObjectLineCacheStats object_line_cache_stats();
void clear_object_line_cache();

}  // namespace toonkit
