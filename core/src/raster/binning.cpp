// binning.cpp: a chunk's screen triangles sorted by tile into its bins, and
// every tile's ranges of them, in submission order.
#include "raster/rasterizer.h"

#include "toonkit/error.h"

#include <cstring>

namespace toonkit::raster_internal {

namespace {

// Copies a triangle with streaming stores: the bins are read by the tile pass
// only once setup is done with every chunk, from memory, so reading their
// lines in before overwriting them (as ordinary stores do) is wasted traffic.
// Successive triangles of a chunk mostly go to the same tile, one after the
// other, so the write-combining buffers fill whole lines.
inline void stream_copy(ScreenTriangle* dst, const ScreenTriangle& src) {
#if defined(__SSE2__) && defined(__x86_64__)  // _mm_stream_si64 is x86-64 only
    static_assert(sizeof(ScreenTriangle) % 8 == 0, "copied in 8-byte words");
    long long words[sizeof(ScreenTriangle) / 8];
    std::memcpy(words, &src, sizeof(words));
    long long* const out = reinterpret_cast<long long*>(dst);
    for (size_t k = 0; k < sizeof(words) / 8; ++k) _mm_stream_si64(out + k, words[k]);
#else
    *dst = src;
#endif
}

}  // namespace

// Copies a chunk's staged triangles into its bins, sorted by tile: the counts
// become where each tile's triangles end.
void Rasterizer::sort_by_tile(const StagedTriangles& staged, ChunkResult& out) {
    const size_t tiles = size_t(m_tiles_x) * size_t(m_tiles_y);
    uint32_t* const ends = out.tile_ends;
    size_t running = 0;
    for (size_t tile = 0; tile < tiles; ++tile) {
        const uint32_t n = ends[tile];
        ends[tile] = uint32_t(running);  // the tile's start, its end once the copy is done
        running += n;
    }
    if (running > UINT32_MAX)
        throw Error(located(m_scene.source, "raster", "more than 2^32 triangle-tile pairs in a chunk of triangles"));
    out.bins.resize(running);
    ScreenTriangle* const bins = out.bins.data();
    for (const ScreenTriangle& t : staged)
        for_each_tile(t, m_tiles_x, [&](size_t tile) { stream_copy(bins + ends[tile]++, t); });
    end_streaming();
}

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
