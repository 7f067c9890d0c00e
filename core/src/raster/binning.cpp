// binning.cpp: every tile's ranges of the chunks' bins (setup sorts each
// chunk's triangles by tile), in chunk order, so in submission order.
#include "raster/rasterizer.h"

namespace toonkit::raster_internal {

// Every tile's ranges of triangles, one per chunk with triangles there, in
// chunk order: so, in submission order.
void Rasterizer::bin() {
    const size_t tiles = size_t(m_tiles_x) * m_tiles_y, chunks = m_chunks.size();
    m_ranges.clear();
    m_range_start.assign(tiles + 1, 0);
    for (size_t tile = 0; tile < tiles; ++tile) {
        m_range_start[tile] = m_ranges.size();
        for (size_t c = 0; c < chunks; ++c) {
            const uint32_t* ends = m_chunks[c].tile_ends;
            const uint32_t begin = tile == 0 ? 0 : ends[tile - 1], end = ends[tile];
            if (end > begin) m_ranges.push_back({m_chunks[c].bins.data() + begin, end - begin});
        }
    }
    m_range_start[tiles] = m_ranges.size();
}

}  // namespace toonkit::raster_internal
