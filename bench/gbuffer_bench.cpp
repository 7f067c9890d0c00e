// bench_gbuffer: scene-load time and G-buffer time (every channel group, or
// the ones asked for), as medians over several runs, for the figures of
// issue 2 and the scaling slopes of issue 8.
//
//   bench_gbuffer [--scene teapot|PATH]... [--size WxH]... [--runs N] [--load-runs N]
//                 [--groups G,G,...] [--threads N] [--dolly F] [--portable] [--digest] [--json OUT]
//
// Beside each wall-clock median it gives the process CPU time per frame (all
// threads): on a shared machine the wall time moves with the others' load,
// the CPU time much less. --dolly F moves the camera F of the way towards the
// scene's centre (0.9 puts it among the triangles, so that many cross the near
// plane). --digest adds a 64-bit FNV-1a hash of every plane's bytes, for
// checking that a change to the rasterizer leaves its output bit for bit.
// --portable keeps the rasterizer off its AVX-512 passes (RasterOptions::
// allow_avx512), to time them against the portable code; each row says which
// ran ("avx512").
//
// For each scene it also prints the camera the frame is seen through (the
// one `toonkit render` would choose, as a row-major camera-to-world matrix)
// and the light, so that bench/blender_frame.py renders the same view, and
// the bytes the mesh arrays and the G-buffer planes take.
#include "bench_util.h"

#include "toonkit/gbuffer.h"
#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/raster.h"

#include <tbb/info.h>

#include <time.h>

#include <cstdio>
#include <sstream>

using namespace toonkit;
using namespace toonkit::bench;

namespace {

Scene load(const std::string& spec) { return spec == "teapot" ? make_teapot_scene() : load_scene(spec); }

Json camera_json(const Camera& c) {
    Json j;
    j["type"] = c.type == Camera::Type::Perspective ? "perspective" : "orthographic";
    Json rows = Json::array();
    for (int r = 0; r < 4; ++r) {
        Json row = Json::array();
        for (int col = 0; col < 4; ++col) row.push_back(c.camera_to_world[col][r]);  // glm is column-major
        rows.push_back(row);
    }
    j["camera_to_world"] = rows;
    j["yfov"] = c.yfov;
    j["ymag"] = c.ymag;
    j["znear"] = c.znear;
    j["zfar"] = c.zfar;
    return j;
}

Json light_json(const Scene& scene) {
    const Light light = scene.lights.empty() ? scene.default_light() : scene.lights.front();
    const Vec3 l = light.to_light(Vec3(0.0f));
    Json j;
    j["type"] = light.type == Light::Type::Directional ? "directional" : "point";
    j["toward_light"] = {l.x, l.y, l.z};
    return j;
}

Json mesh_bytes(const Scene& scene) {
    size_t positions = 0, normals = 0, uvs = 0, indices = 0, materials = 0;
    for (const auto& m : scene.meshes) {
        positions += m.positions.capacity() * sizeof(Vec3);
        normals += m.normals.capacity() * sizeof(Vec3);
        uvs += m.uvs.capacity() * sizeof(Vec2);
        indices += m.indices.capacity() * sizeof(uint32_t);
        materials += m.triangle_materials.capacity() * sizeof(uint32_t);
    }
    Json j;
    j["positions"] = positions;
    j["normals"] = normals;
    j["uvs"] = uvs;
    j["indices"] = indices;
    j["triangle_materials"] = materials;
    j["total"] = positions + normals + uvs + indices + materials;
    return j;
}

double process_cpu_ms() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

// FNV-1a over the plane's bytes, as hex.
std::string digest(const Plane& plane) {
    uint64_t h = 14695981039346656037ull;
    const auto* bytes = reinterpret_cast<const unsigned char*>(plane.data());
    for (size_t i = 0; i < plane.size() * sizeof(float); ++i) h = (h ^ bytes[i]) * 1099511628211ull;
    char text[17];
    std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(h));
    return text;
}

}  // namespace

int main(int argc, char** argv) {
    Args args(argc, argv,
              "bench_gbuffer [--scene teapot|PATH]... [--size WxH]... [--runs N] [--load-runs N] "
              "[--groups G,G,...] [--threads N] [--dolly F] [--portable] [--digest] [--json OUT]");
    std::vector<std::string> scenes = args.values("--scene");
    std::vector<std::string> sizes = args.values("--size");
    const int runs = args.integer("--runs", 7);
    const int load_runs = args.integer("--load-runs", 5);
    const int threads = args.integer("--threads", 0);
    const std::string groups_text = args.value("--groups", "");
    const std::string out_path = args.value("--json", "");
    const double dolly = std::stod(args.value("--dolly", "0"));
    const bool want_digest = args.flag("--digest");
    const bool portable = args.flag("--portable");
    args.finish();
    if (scenes.empty()) scenes.push_back("teapot");
    if (sizes.empty()) sizes.push_back("1920x1080");

    ChannelSet groups;
    if (groups_text.empty()) {
        // A still's channels, the ones the rasterizer writes (the same
        // planes as before the motion and NdotL groups came).
        for (const auto& g : all_aov_groups(false))
            if (is_rasterized(g)) groups.insert(g);
    } else {
        std::istringstream in(groups_text);
        for (std::string g; std::getline(in, g, ',');) {
            if (!is_channel_group(g)) args.fail("--groups: unknown channel group '" + g + "'");
            groups.insert(g);
        }
    }

    Json result;
    result["benchmark"] = "gbuffer";
    result["load_1min_at_start"] = load_average_1min();
    result["threads"] = threads > 0 ? threads : tbb::info::default_concurrency();
    result["groups"] = std::vector<std::string>(groups.begin(), groups.end());
    Json rows = Json::array();

    try {
        for (const auto& spec : scenes) {
            std::vector<double> load_ms;
            for (int i = 0; i < load_runs; ++i) {
                const auto t0 = Clock::now();
                Scene s = load(spec);
                load_ms.push_back(ms_since(t0));
            }
            const Scene scene = load(spec);
            for (const auto& size : sizes) {
                int w = 0, h = 0;
                args.size(size, w, h);
                Camera camera = choose_camera(scene, "", float(w) / float(h));
                if (dolly != 0.0) {
                    Vec3 lo, hi;
                    scene.bounds(lo, hi);
                    const Vec3 to_centre = 0.5f * (lo + hi) - camera.position();
                    camera.camera_to_world[3] += Vec4(float(dolly) * to_centre, 0.0f);
                }
                RasterOptions ro;
                ro.width = w;
                ro.height = h;
                ro.groups = groups;
                ro.threads = threads;
                ro.allow_avx512 = !portable;
                RasterStats stats;
                size_t gbuffer_bytes = 0, planes = 0;
                std::vector<double> cpu_ms;
                std::vector<double> pass_ms[4];  // vertices, setup, binning, tiles
                Json digests;
                const auto raster_ms = time_runs(runs, 1, [&] {
                    const double cpu0 = process_cpu_ms();
                    GBuffer g = rasterize_gbuffer(scene, camera, ro, &stats);
                    cpu_ms.push_back(process_cpu_ms() - cpu0);
                    const double pass[4] = {stats.vertices_ms, stats.setup_ms, stats.binning_ms, stats.tiles_ms};
                    for (int k = 0; k < 4; ++k) pass_ms[k].push_back(pass[k]);
                    gbuffer_bytes = 0;
                    planes = g.planes().size();
                    for (const auto& [name, plane] : g.planes()) gbuffer_bytes += plane.size() * sizeof(float);
                });
                cpu_ms.erase(cpu_ms.begin());  // the warm-up's
                for (auto& p : pass_ms) p.erase(p.begin());
                if (want_digest) {  // one more frame, untimed
                    const GBuffer g = rasterize_gbuffer(scene, camera, ro);
                    for (const auto& [name, plane] : g.planes()) digests[name] = digest(plane);
                }
                Json row;
                row["scene"] = spec;
                row["triangles"] = scene.triangle_count();
                row["width"] = w;
                row["height"] = h;
                row["megapixels"] = double(w) * h / 1e6;
                row["load"] = summary(load_ms);
                row["raster"] = summary(raster_ms);
                row["raster_cpu"] = summary(cpu_ms);
                row["raster_passes"] = {{"vertices", summary(pass_ms[0])}, {"setup", summary(pass_ms[1])},
                                        {"binning", summary(pass_ms[2])}, {"tiles", summary(pass_ms[3])}};
                if (want_digest) row["digest"] = digests;
                row["avx512"] = stats.avx512;
                row["triangles_culled"] = stats.triangles_culled;
                row["triangles_clipped"] = stats.triangles_clipped;
                row["triangles_outside"] = stats.triangles_outside;
                row["pixels_covered"] = stats.pixels_covered;
                row["tiles_empty"] = stats.tiles_empty;
                row["tiles_total"] = stats.tiles_total;
                row["bytes"] = {{"mesh", mesh_bytes(scene)}, {"gbuffer_planes", planes},
                                {"gbuffer", gbuffer_bytes}};
                row["camera"] = camera_json(camera);
                row["light"] = light_json(scene);
                rows.push_back(row);
                std::fprintf(stderr,
                             "%-40s %9zu tris %5dx%-5d load %8.2f ms  gbuffer %8.2f ms, cpu %8.2f ms (median of %d)\n",
                             spec.c_str(), scene.triangle_count(), w, h, median(load_ms), median(raster_ms),
                             median(cpu_ms), runs);
                std::fprintf(stderr, "  passes (medians, ms): vertices %.2f, setup %.2f, binning %.2f, tiles %.2f\n",
                             median(pass_ms[0]), median(pass_ms[1]), median(pass_ms[2]), median(pass_ms[3]));
                if (want_digest) {
                    for (const auto& [name, hash] : digests.items())
                        std::fprintf(stderr, "  %-12s %s\n", name.c_str(), hash.get<std::string>().c_str());
                }
            }
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_gbuffer: %s\n", e.what());
        return 1;
    }
    result["rows"] = rows;
    result["peak_rss_bytes"] = peak_rss_bytes();
    result["load_1min_at_end"] = load_average_1min();
    emit(result, out_path);
    return 0;
}
