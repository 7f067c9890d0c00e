// bench_object_lines: issue 26's object-space geometry on one mesh at one
// size: the intersection lines of the mesh and a plane through it, the
// silhouette, crease and border lines with hidden lines (max_qi) against
// without, and how the rays' QI 0 agrees with the G-buffer's visibility.
//
//   bench_object_lines --scene PATH [--size WxH] [--runs N] [--max-qi N] [--json OUT]
//
// The plane goes through the mesh's bounding-box centre, tilted (normal
// (0.3, 1, 0.2)), and reaches past the box. Intersections are timed with the
// ray-query structure built afresh each run (a still's first frame) and kept
// (the frames after it); the line kinds interleave max_qi 0 and max_qi N.
#include "bench_util.h"

#include "toonkit/loaders.h"
#include "toonkit/object_lines.h"
#include "toonkit/pipeline.h"
#include "toonkit/raster.h"
#include "toonkit/raytrace.h"

#include <glm/gtc/matrix_transform.hpp>


using namespace toonkit;
using namespace toonkit::bench;

int main(int argc, char** argv) {
    Args args(argc, argv, "bench_object_lines --scene PATH [--size WxH] [--runs N] [--max-qi N] [--json OUT]");
    const std::string path = args.value("--scene", "");
    const std::string size = args.value("--size", "1920x1080");
    const int runs = args.integer("--runs", 5);
    const int max_qi = args.integer("--max-qi", 2);
    const std::string out_path = args.value("--json", "");
    args.finish();
    if (path.empty()) args.fail("--scene is required");
    int w = 0, h = 0;
    args.size(size, w, h);

    Scene scene = load_scene(path);
    const Camera camera = choose_camera(scene, "", float(w) / float(h));
    Vec3 lo, hi;
    scene.bounds(lo, hi);
    const float diagonal = glm::length(hi - lo);
    size_t mesh_triangles = 0;  // of every instance
    for (const Instance& i : scene.instances)
        if (i.mesh < scene.meshes.size()) mesh_triangles += scene.meshes[i.mesh].triangle_count();
    Scene with_plane = scene;
    with_plane.meshes.push_back(make_plane_mesh(2.0f * diagonal, 1));
    Instance plane;
    plane.mesh = uint32_t(with_plane.meshes.size() - 1);
    plane.object_id = uint32_t(with_plane.instances.size() + 1);
    // make_plane_mesh faces +Z: turn +Z onto the tilted normal.
    const Vec3 normal = glm::normalize(Vec3(0.3f, 1.0f, 0.2f));
    const Vec3 axis = glm::cross(Vec3(0, 0, 1), normal);
    const float angle = std::acos(glm::dot(Vec3(0, 0, 1), normal));
    plane.object_to_world = glm::rotate(glm::translate(Mat4(1.0f), 0.5f * (lo + hi)), angle, glm::normalize(axis));
    with_plane.instances.push_back(plane);

    RasterOptions ro;
    ro.width = w;
    ro.height = h;
    ro.groups = {"Z", "id"};
    const GBuffer g = rasterize_gbuffer(scene, camera, ro);
    const GBuffer gp = rasterize_gbuffer(with_plane, camera, ro);

    Json result;
    result["scene"] = path;
    result["triangles"] = mesh_triangles;
    result["size"] = size;
    result["load_1min"] = load_average_1min();

    // Intersections: built afresh, then kept.
    ObjectLineStats is;
    std::vector<Polyline> lines;
    const auto built_ms = time_runs(runs, 0, [&] {
        RaySceneCache::global().clear();
        lines = object_lines(with_plane, camera, gp, ObjectEdgeKind::Intersection, {}, &is);
    });
    const auto kept_ms = time_runs(runs, 1, [&] {
        lines = object_lines(with_plane, camera, gp, ObjectEdgeKind::Intersection, {}, &is);
    });
    const auto structure_ms = time_runs(runs, 0, [&] {
        RaySceneCache::global().clear();
        RaySceneCache::Outcome outcome;
        RayPartCounts parts;
        RaySceneCache::global().get(with_plane, outcome, parts);
    });
    size_t points = 0;
    for (const Polyline& l : lines) points += l.points.size();
    Json inter;
    inter["with_structure_build"] = summary(built_ms);
    inter["structure_kept"] = summary(kept_ms);
    inter["structure_build_alone"] = summary(structure_ms);
    inter["edges_traced"] = is.edge_rays;
    inter["crossing_pairs"] = is.intersection_segments;
    inter["chains"] = lines.size();
    inter["points"] = points;
    result["intersection_with_plane"] = inter;
    std::printf("intersection (%zu triangles + plane, %s): %.1f ms with the structure built (%.1f ms of it), "
                "%.1f ms kept; %zu edges traced, %zu crossing pairs, %zu chains\n",
                mesh_triangles, size.c_str(), median(built_ms), median(structure_ms), median(kept_ms), is.edge_rays,
                is.intersection_segments, lines.size());

    // Hidden lines against visible only, and the agreement of QI 0 with the G-buffer.
    RaySceneCache::global().clear();
    for (ObjectEdgeKind kind : {ObjectEdgeKind::Silhouette, ObjectEdgeKind::Crease, ObjectEdgeKind::Border}) {
        ObjectLineOptions visible, hidden, measure;
        hidden.max_qi = max_qi;
        measure.measure_qi = true;
        ObjectLineStats hs, ms;
        object_lines(scene, camera, g, kind, hidden, &hs);  // builds the structure once
        std::vector<double> visible_ms, hidden_ms;
        time_interleaved(runs, 1, [&] { object_lines(scene, camera, g, kind, visible); },
                         [&] { object_lines(scene, camera, g, kind, hidden, &hs); }, visible_ms, hidden_ms);
        object_lines(scene, camera, g, kind, measure, &ms);
        const size_t samples = ms.qi_both_visible + ms.qi_both_hidden + ms.qi_only_gbuffer_visible + ms.qi_only_ray_visible;
        Json k;
        k["visible_only"] = summary(visible_ms);
        k["with_hidden"] = summary(hidden_ms);
        k["max_qi"] = max_qi;
        k["hidden_pieces"] = hs.pieces_hidden;
        k["qi_rays"] = hs.rays;
        k["samples"] = samples;
        k["both_visible"] = ms.qi_both_visible;
        k["both_hidden"] = ms.qi_both_hidden;
        k["only_gbuffer_visible"] = ms.qi_only_gbuffer_visible;
        k["only_ray_visible"] = ms.qi_only_ray_visible;
        k["only_gbuffer_visible_by_window"] = ms.qi_only_gbuffer_visible_by_window;
        const double agree = samples ? double(ms.qi_both_visible + ms.qi_both_hidden) / double(samples) : 1.0;
        k["agreement"] = agree;
        result[to_string(kind)] = k;
        std::printf("%s: %.1f ms visible only, %.1f ms with hidden (max_qi %d: %zu rays, %zu hidden pieces); "
                    "QI 0 and the G-buffer agree on %.4f of %zu samples (G-buffer only %zu, %zu of them through the 3x3 "
                    "window; ray only %zu)\n",
                    to_string(kind), median(visible_ms), median(hidden_ms), max_qi, hs.rays, hs.pieces_hidden, agree,
                    samples, ms.qi_only_gbuffer_visible, ms.qi_only_gbuffer_visible_by_window, ms.qi_only_ray_visible);
    }
    emit(result, out_path);
    return 0;
}
