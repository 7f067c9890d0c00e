// bench_error_frames: the images bench/run measures against the reference
// renders (issue 8's error axis), one setting at a time, untimed:
//
//   bench_error_frames --scene PATH --style STYLE.json [--size WxH] [--ssaa N] --out PREFIX
//
// writes
//   PREFIX.fill.png   the style's fill alone (its edges removed) over a transparent
//                     background: `toonkit compare --mode fill` against Blender's fill.png
//   PREFIX.lines.png  the style's lines alone: the same edge plugins, line width and
//                     supersampling, drawn over a white fill (every material made white
//                     and untextured, the `flat` shader): `--mode lines` against
//                     Freestyle's lines.png. A dark fill band would otherwise read as a
//                     line. (Edge sources on albedo are then constant and skipped: use
//                     it for geometric edges, which is what Freestyle draws.)
//   PREFIX.aovs.exr   the resolved N and A: `--mode normals` against channels.exr
#include "bench_util.h"

#include "toonkit/image_io.h"
#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/registry.h"
#include "toonkit/style.h"

#include <cstdio>
#include <sstream>

using namespace toonkit;
using namespace toonkit::bench;

int main(int argc, char** argv) {
    Args args(argc, argv,
              "bench_error_frames --scene PATH --style STYLE.json [--size WxH] [--ssaa N] --out PREFIX");
    const std::string scene_path = args.value("--scene", "");
    const std::string style_path = args.value("--style", "");
    const std::string size = args.value("--size", "640x480");
    const int ssaa = args.integer("--ssaa", 1);
    const std::string prefix = args.value("--out", "");
    args.finish();
    if (scene_path.empty() || style_path.empty() || prefix.empty()) args.fail("--scene, --style and --out are needed");
    RenderOptions options;
    {
        char x = 0;
        std::istringstream in(size);
        if (!(in >> options.width >> x >> options.height) || x != 'x') args.fail("--size: '" + size + "' is not WxH");
    }
    options.ssaa = ssaa;
    try {
        Registry& registry = Registry::global();
        const Scene scene = load_scene(scene_path);
        const Style style = Style::load(style_path, registry);

        Style fill_style = style;
        fill_style.edges.clear();
        fill_style.background.w = 0.0f;
        options.extra_groups = {"N", "A"};
        Frame fill = render(scene, fill_style, options, registry);
        write_image(prefix + ".fill.png", fill.image);
        write_exr(prefix + ".aovs.exr", {{"N.X", &fill.aovs.plane("N.X")},
                                         {"N.Y", &fill.aovs.plane("N.Y")},
                                         {"N.Z", &fill.aovs.plane("N.Z")},
                                         {"A", &fill.aovs.plane("A")}});

        Scene white = scene;
        for (auto& m : white.materials) {
            m.base_color = Vec4(1.0f);
            m.base_color_texture = -1;
        }
        white.textures.clear();
        Style line_style = style;
        const PluginHandle& flat = registry.get("flat");
        line_style.shader = PluginUse{"flat", default_params(flat.info().params), "shader"};
        line_style.background = Vec4(1.0f, 1.0f, 1.0f, 0.0f);
        options.extra_groups.clear();
        Frame lines = render(white, line_style, options, registry);
        write_image(prefix + ".lines.png", lines.image);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_error_frames: %s\n", e.what());
        return 1;
    }
    return 0;
}
