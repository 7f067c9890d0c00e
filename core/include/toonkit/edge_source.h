// toonkit/edge_source.h: what the image-space edge plugins (sobel, contour)
// filter, prepared once here so that both treat a source the same way.
//
// A source is a G-buffer channel group, or the paper's light-based normal map
// computed from N. Around each tile the plugin asks for a window: the tile
// grown by the kernel's margin, clipped to the image, with the source turned
// into finite planes the kernels can read:
//   Z           ln(Z): a difference of ln Z is a relative depth difference, so
//               depth edges do not depend on the scene's scale (scaling the
//               scene and its camera by s adds ln s to every pixel). The
//               background (Z = +inf) becomes ln(FLT_MAX) ~ 88.7, far behind
//               any surface (ln 1e6 ~ 13.8), so it is never subtracted as inf.
//   Nv, N       the normal as stored; the background is 0 (the paper's black
//               normal map background), so silhouettes show in normal edges.
//   normal_map  light_normal_map(N, mode) of shading.h, background 0.
//   albedo, uv  background pixels take the value of the nearest covered pixel
//               in the window: these are the paper's texture discontinuities,
//               and a silhouette is not one (so a detector on a scene whose
//               albedo cannot vary draws nothing, and can be skipped).
// With `grey`, a three-channel source becomes one plane: the paper's
// 0.3 R + 0.59 G + 0.11 B (of the signed components for a normal).
//
// Whatever the source, a plugin's output is 0 on background pixels: a
// silhouette is found once, on the object's side (mask_background).
#pragma once

#include "toonkit/gbuffer.h"
#include "toonkit/image.h"
#include "toonkit/scene.h"
#include "toonkit/shading.h"

#include <optional>
#include <string>
#include <vector>

namespace toonkit {

enum class EdgeSource { Depth, ViewNormal, WorldNormal, Albedo, Uv, NormalMap };

// "Z", "Nv", "N", "albedo", "uv", "normal_map": the names a style uses.
const std::vector<std::string>& edge_source_names();
// Throws toonkit::Error naming `place` for another name.
EdgeSource parse_edge_source(const std::string& name, const std::string& place = "");
const std::string& edge_source_name(EdgeSource source);
int edge_source_channel_count(EdgeSource source);
// The channel groups a source reads (always with Z, which tells the
// background).
ChannelSet edge_source_groups(EdgeSource source);
// Why the source cannot vary over this scene's surfaces, or nothing: albedo
// with no texture and one base colour on every material drawn; uv when no
// drawn mesh has texture coordinates.
std::optional<std::string> edge_source_constant_reason(EdgeSource source, const Scene& scene);

struct EdgeSourceOptions {
    EdgeSource source = EdgeSource::Depth;
    bool grey = false;  // three-channel sources to one greyscale plane
    NormalMapMode normal_map_mode = NormalMapMode::TwoPass;
};

struct EdgeWindow {
    Rect area;                  // image pixels: the tile grown by the margin, clipped
    std::vector<Plane> planes;  // area-sized: one per channel, or one grey plane
    // What the kernels filter over `tile`: the planes above, or, for a source
    // read as stored (Nv, N without grey), the G-buffer's own planes, with no
    // copy; `tile` is in the pixels of these planes. Either way the kernels
    // read the same values (clamped at the image border).
    std::vector<const Plane*> sources;
    Rect tile;

    // Moved, never copied: `sources` may point into `planes`.
    EdgeWindow() = default;
    EdgeWindow(EdgeWindow&&) = default;
    EdgeWindow& operator=(EdgeWindow&&) = default;
    EdgeWindow(const EdgeWindow&) = delete;
    EdgeWindow& operator=(const EdgeWindow&) = delete;
};

// Throws toonkit::Error when the G-buffer lacks a channel the source reads.
EdgeWindow make_edge_window(const GBuffer& gbuffer, const EdgeSourceOptions& options, const Rect& tile, int margin);

// out = 0 on the pixels of `tile` where Z is the background (+inf).
void mask_background(const GBuffer& gbuffer, const Rect& tile, Plane& out);

}  // namespace toonkit
