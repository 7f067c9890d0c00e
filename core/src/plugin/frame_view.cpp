// The typed accessors of a plugin's FrameView, and the host filling one.
#include "toonkit/error.h"
#include "toonkit/plugin_host.h"

#include <algorithm>

namespace toonkit {

namespace {

// The channel of `group`, or an Error saying the plugin did not ask for it.
const Plane& channel(const GBuffer& gbuffer, const std::string& group, const std::string& name) {
    if (!gbuffer.has(name))
        throw Error("the frame has no '" + group + "' channels (" + name +
                    "): list '" + group + "' in the plugin's reads()");
    return gbuffer.plane(name);
}

}  // namespace

const Plane& FrameView::depth() const { return channel(*m_gbuffer, "Z", "Z"); }
const Plane& FrameView::coverage() const { return channel(*m_gbuffer, "A", "A"); }
VectorPlanes FrameView::normal() const {
    return {channel(*m_gbuffer, "N", "N.X"), channel(*m_gbuffer, "N", "N.Y"), channel(*m_gbuffer, "N", "N.Z")};
}
VectorPlanes FrameView::view_normal() const {
    return {channel(*m_gbuffer, "Nv", "Nv.X"), channel(*m_gbuffer, "Nv", "Nv.Y"), channel(*m_gbuffer, "Nv", "Nv.Z")};
}
ColorPlanes FrameView::albedo() const {
    return {channel(*m_gbuffer, "albedo", "albedo.R"), channel(*m_gbuffer, "albedo", "albedo.G"),
            channel(*m_gbuffer, "albedo", "albedo.B")};
}
UvPlanes FrameView::uv() const { return {channel(*m_gbuffer, "uv", "uv.U"), channel(*m_gbuffer, "uv", "uv.V")}; }
const Plane& FrameView::object_id() const { return channel(*m_gbuffer, "id", "id.object"); }
const Plane& FrameView::material_id() const { return channel(*m_gbuffer, "id", "id.material"); }

const Plane& FrameView::plane(const std::string& name) const {
    return channel(*m_gbuffer, name.substr(0, name.find('.')), name);
}

DepthRange FrameView::depth_range() const {
    if (!m_depth_range) throw Error("the frame has no depth range: the host measured no per-tile depths");
    return *m_depth_range;
}

FrameView make_frame_view(const GBuffer& gbuffer, const RasterStats& raster) {
    std::optional<DepthRange> range;
    // The rasterizer measures each tile's depths as it writes them; the
    // frame's range is theirs, without a scan of the planes.
    if (raster.tile_z_min.size() == raster.tile_has_geometry.size() &&
        raster.tile_z_max.size() == raster.tile_z_min.size()) {
        DepthRange r;
        for (size_t t = 0; t < raster.tile_z_min.size(); ++t) {
            r.nearest = std::min(r.nearest, raster.tile_z_min[t]);
            r.farthest = std::max(r.farthest, raster.tile_z_max[t]);
        }
        range = r;
    }
    TileGeometry tiles;
    tiles.size = kTileSize;
    tiles.tiles_x = raster.tiles_x;
    tiles.tiles_y = raster.tiles_y;
    tiles.flags = raster.tile_has_geometry.data();
    return FrameView(gbuffer, range, tiles);
}

}  // namespace toonkit
