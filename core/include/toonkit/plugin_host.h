// toonkit/plugin_host.h: the host's side of a plugin's frame view.
//
// The pipeline fills each frame's FrameView (plugin.h) from the G-buffer and
// the rasterizer's statistics; so do the tests and benchmarks that call a
// plugin's class directly. Plugins do not include this: it brings in the
// rasterizer's header.
#pragma once

#include "toonkit/plugin.h"
#include "toonkit/raster.h"

namespace toonkit {

// The view of `gbuffer` with the frame's depth range (from the per-tile
// depths, when `raster` has them) and its tiles' geometry flags. Holds
// pointers into both, which must outlive it.
FrameView make_frame_view(const GBuffer& gbuffer, const RasterStats& raster);

}  // namespace toonkit
