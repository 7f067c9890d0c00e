// toonkit/object_lines.h: object-space lines (the edges Blender's Freestyle
// draws, and where surfaces cross), shared by the silhouette, crease, border
// and intersection plugins.
//
// Each instance's mesh is welded by position (a cube with split normals is
// still one closed surface) and its edges are classified in camera space:
//   silhouette  an edge of two faces, one front-facing and one back-facing
//               from the camera (the eye point; the view axis when
//               orthographic);
//   crease      an edge of two faces meeting at a dihedral angle below
//               `crease_angle_deg` (180 is flat; Freestyle's default 134.43,
//               so a cube's 90-degree edges are creases);
//   border      an edge of one face (an open mesh's rim);
//   material_boundary  an edge of two faces of different materials (the
//               border kind makes them too, with `material_boundaries`, as
//               chains of their own kind);
//   intersection  where two triangles that share no vertex cross, of two
//               instances or of one mesh (self-intersection): each welded
//               edge is traced through the scene's ray-query structure
//               (raytrace.h), each point where an edge of one triangle
//               crosses another is a node, and the two nodes of a pair of
//               crossing triangles are a segment, so segments chain through
//               the edges they share.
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
// Hidden lines (max_qi > 0): the samples on the image that no kept visible
// run covers get their quantitative invisibility from a ray from the eye (the
// near plane; along the view axis when orthographic) to the sample, through
// the ray-query structure: the number of surfaces it crosses whose depth d
// satisfies z > (1 + depth_tolerance) * d, the visible test's relative
// margin, not counting the line's own faces, and counting once the triangles
// of one instance crossed at one point (a ray through a mesh edge or vertex).
// The G-buffer decides what is visible, so turning hidden lines on changes no
// visible line; a hidden sample the ray finds clear (a visible run too short
// to keep, the 3x3 test's rim) counts 1. Runs of one QI up to max_qi are
// pieces, touching the runs next to them; nothing is traced when max_qi is 0.
//
// What each line carries (lines.h): per point its camera-space position and
// the dihedral angle of its edge (NaN for a border and an intersection; the
// first point of a chain takes its first edge's); per chain its instance, its
// material (an edge's face that faces the camera, else the one whose third
// corner is nearer; an intersection's face of the first instance), the other
// face's material for a material boundary, the second instance of an
// intersection (instance <= instance_b), and its QI. Chaining joins pieces of
// one kind and one QI, and a material boundary's pieces of one pair of
// materials and an intersection's of one pair of instances; a chain's per-line
// attributes other than those are its first piece's.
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

enum class ObjectEdgeKind { Silhouette, Crease, Border, MaterialBoundary, Intersection };
// "silhouette", "crease", "border", "material_boundary", "intersection"
const char* to_string(ObjectEdgeKind kind);

struct ObjectLineOptions {
    float crease_angle_deg = 134.43f;
    // With kind Border: the material boundaries too (as their own kind).
    bool material_boundaries = true;
    float depth_tolerance = 0.01f;
    // Hidden parts of QI 1 .. max_qi too (RenderContext::max_qi); 0: none.
    int max_qi = 0;
    // Traces every sample on the image, visible ones too, and counts how the
    // ray's QI 0 agrees with the G-buffer test (ObjectLineStats::qi_*): for
    // tests and bench/run's figure, not for rendering.
    bool measure_qi = false;
};

struct ObjectLineStats {
    size_t edges = 0;          // welded edges of all instances
    size_t selected = 0;       // of the kind asked for
    size_t segments_visible = 0;  // visible runs before chaining
    // Meshes whose welded topology came from the cache (an earlier frame, or
    // another kind of this one) and those whose topology was built.
    size_t topologies_reused = 0, topologies_built = 0;
    size_t pieces_hidden = 0;    // hidden runs before chaining
    size_t rays = 0;             // QI rays traced
    // With measure_qi, the samples on the image: visible by the G-buffer and
    // clear by the ray, hidden by both, visible but covered by the ray, and
    // hidden but clear by the ray.
    size_t qi_both_visible = 0, qi_both_hidden = 0, qi_only_gbuffer_visible = 0, qi_only_ray_visible = 0;
    // Of qi_only_gbuffer_visible, those the G-buffer test passes only through
    // its 3x3 window (its own pixel is nearer than the sample).
    size_t qi_only_gbuffer_visible_by_window = 0;
    size_t edge_rays = 0;               // intersection: welded edges traced
    size_t intersection_segments = 0;   // pairs of crossing triangles
};

// Polylines in working pixel coordinates of `gbuffer` (its Z is the depth
// test). Throws toonkit::Error when the G-buffer has no Z, or when the
// ray-query module (hidden lines, intersections) cannot be loaded.
std::vector<Polyline> object_lines(const Scene& scene, const Camera& camera, const GBuffer& gbuffer,
                                   ObjectEdgeKind kind, const ObjectLineOptions& options,
                                   ObjectLineStats* stats = nullptr);

class PassReport;
struct RenderContext;
// A line plugin's lines(): object_lines of its kind on the context's scene,
// camera and G-buffer, with the host's max_qi, reported under the kind's
// name (report_object_lines).
void object_line_pass(const RenderContext& ctx, ObjectEdgeKind kind, ObjectLineOptions options,
                      std::vector<Polyline>& out);

// A line plugin's counters for --stats: "<kind> edges" (selected; for
// intersections the pairs of crossing triangles), "<kind> topology reused" /
// "<kind> topology built" (meshes), and with hidden lines "<kind> hidden
// pieces" and "<kind> qi rays".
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
