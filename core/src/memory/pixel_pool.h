// pixel_pool.h (internal): pixel storage kept from frame to frame.
//
// A 1920x1080 frame makes some twenty large buffers (G-buffer planes, the
// shader's fill, the edge masks). Fresh memory costs a page fault per page
// on its first touch, and with transparent huge pages the kernel also zeroes
// (and may compact) every 2 MiB of it, which can cost more than the frame's
// own passes over the same bytes (docs/performance.md, "Memory"). So buffers
// come from here: storage of the size
// asked for that nobody holds any more (the caller dropped its frame, and
// every copy and numpy view of its buffers), or new storage when there is
// none. Reused storage has the contents the last frame left: a taker writes
// every value before it is read, or clears what it will not write.
//
// What it keeps: at most kPoolBytes (1 GiB), and no storage that has not been
// taken in the last kStaleTakes takes (a frame takes about twenty), so frames
// of a new size replace the old size's buffers instead of adding to them.
#pragma once

#include "toonkit/image.h"

#include <cstddef>
#include <memory>

namespace toonkit {

// n floats, contents unspecified (see above). Thread-safe.
std::shared_ptr<PixelStorage> reusable_storage(size_t n);

inline Plane reusable_plane(int width, int height) {
    return Plane(width, height, reusable_storage(size_t(width) * size_t(height)));
}

inline ImageRGBA reusable_image(int width, int height) {
    return ImageRGBA(width, height, reusable_storage(size_t(width) * size_t(height) * 4));
}

}  // namespace toonkit
