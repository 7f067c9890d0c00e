// tile_depths.h: the per-tile depth ranges of a G-buffer made some other way
// than by rasterize_gbuffer (by hand, in the shader tests), measured from its
// planes as the rasterizer reports them.
#pragma once

#include "toonkit/gbuffer.h"
#include "toonkit/raster.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace toonkit::test_support {

// Sets raster.tile_z_min and tile_z_max from a G-buffer's Z over its covered
// pixels (A > 0, Z finite): the least and greatest Z per tile of kTileSize
// pixels, row-major, +inf and -inf where a tile has none.
inline void measure_tile_depths(const GBuffer& gbuffer, RasterStats& raster) {
    const Plane& a = gbuffer.plane("A");
    const Plane& z = gbuffer.plane("Z");
    const int tiles_x = (a.width() + kTileSize - 1) / kTileSize, tiles_y = (a.height() + kTileSize - 1) / kTileSize;
    raster.tile_z_min.assign(size_t(tiles_x) * size_t(tiles_y), std::numeric_limits<float>::infinity());
    raster.tile_z_max.assign(size_t(tiles_x) * size_t(tiles_y), -std::numeric_limits<float>::infinity());
    for (int y = 0; y < a.height(); ++y)
        for (int x = 0; x < a.width(); ++x) {
            const float d = z.at(x, y);
            if (!(a.at(x, y) > 0.0f) || !std::isfinite(d)) continue;
            const size_t tile = size_t(y / kTileSize) * size_t(tiles_x) + size_t(x / kTileSize);
            raster.tile_z_min[tile] = std::min(raster.tile_z_min[tile], d);
            raster.tile_z_max[tile] = std::max(raster.tile_z_max[tile], d);
        }
}

}  // namespace toonkit::test_support
