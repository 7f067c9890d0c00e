// toonkit/pipeline.h: scene + style -> frame.
//
// The pipeline is a small pull graph: the outputs pull from the shader and
// the edge detectors, which pull channel groups from the rasterizer. Only
// what is reachable is computed: the rasterizer is asked for the union of the
// groups the active plugins read; tiles with no geometry skip shading and
// filtering; a detector whose source cannot vary is skipped. Every skip is in
// Frame::stats with its reason.
#pragma once

#include "toonkit/gbuffer.h"
#include "toonkit/image.h"
#include "toonkit/lines.h"
#include "toonkit/strokes.h"
#include "toonkit/motion.h"
#include "toonkit/scene.h"
#include "toonkit/stats.h"
#include "toonkit/style.h"

#include <string>
#include <utility>
#include <vector>

namespace toonkit {

class Registry;

struct RenderOptions {
    int width = 640, height = 480;
    int ssaa = 1;         // supersampling factor per axis, 1..8
    std::string camera;   // name; empty: the scene's first camera (or a framing one)
    int threads = 0;      // 0: all cores
    // Extra channel groups to rasterize even if no plugin reads them (for AOV output).
    ChannelSet extra_groups;
    // Whether Frame::aovs is filled (the G-buffer and edge masks filtered down
    // to the output resolution). The command line asks only with --aovs:
    // with supersampling the filter is a pass over every plane.
    bool aovs = true;
    // The poses of the frames before and after, for the motion group
    // (toonkit/motion.h); null: motion is 0 everywhere (a still). Not owned.
    const FrameMotion* motion = nullptr;
};

struct Frame {
    ImageRGBA image;   // linear RGBA, output resolution
    // Resolved channels at output resolution, plus one "edges.<i>_<plugin>"
    // plane per detector of the style, i its index there: an image-space
    // detector's mask, an object-space one's line coverage, zeros for a
    // skipped one (empty when not asked for).
    GBuffer aovs;
    std::vector<Polyline> lines;  // every detector's lines, output pixel coordinates
    // What each line set drew, in output pixel coordinates (widths too; the
    // masks are not kept): what `--svg` writes.
    std::vector<LineSetStrokes> strokes;
    Stats stats;
    // The shader's fill is signed (PassReport::set_signed_fill): `image` holds
    // values in [-1, 1]; write it with WriteOptions::signed_values.
    bool signed_fill = false;
};

// The frame's channels in the order of an AOV file (`toonkit render --aovs`,
// Frame.write_aovs() in Python): the G-buffer's groups in channel_groups()
// order, each group's channels in channels_of() order, then the edge masks
// "edges.<i>_<plugin>" by name. Only the channels the frame holds.
std::vector<std::pair<std::string, const Plane*>> aov_channels(const Frame& frame);

// Throws toonkit::Error (bad options, unknown camera, a failing plugin named).
Frame render(const Scene& scene, const Style& style, const RenderOptions& options,
             Registry& registry);

// The camera a render uses: by name, else the first, else a framing camera.
Camera choose_camera(const Scene& scene, const std::string& name, float aspect);

// Largest accepted image side and pixel count (buffers beyond these would not
// fit in memory); checked before anything is allocated.
constexpr int kMaxImageSide = 32768;
constexpr int64_t kMaxWorkingPixels = int64_t(1) << 28;

}  // namespace toonkit
