// large_buffers.h (internal): where PixelAllocator's large buffers live
// (image.h: allocate_large_buffer, free_large_buffer).
//
// A first touch of fresh memory is a page fault in which the kernel zeroes
// the page, and on a virtual machine the host may have to fault it in too:
// a frame's first touches can cost more than its passes (docs/performance.md,
// "Memory"). So large buffers share one region of address space on
// transparent huge pages, first fit in 64 KiB granules:
//   - buffers pack: the planes of a small G-buffer share huge pages instead
//     of taking one each, and a small array shares a huge page with its
//     neighbours instead of faulting in many 4 KiB pages;
//   - memory a buffer gave back goes, already faulted in, to the next one:
//     within a frame (the object lines' sort scratch to the crease normals)
//     and across frames.
// Freed memory is kept faulted in up to keep_free_bytes (counted roughly: see
// free()); past that, freed ranges are given back to the kernel.
#pragma once

#include <cstddef>
#include <map>
#include <mutex>

namespace toonkit {

class LargeBufferRegion {
public:
    static constexpr size_t kGranule = size_t(64) << 10;

    // Reserves `bytes` of address space (rounded up to 2 MiB); none is
    // faulted in until used. valid() is false when the mapping failed.
    LargeBufferRegion(size_t bytes, size_t keep_free_bytes);
    ~LargeBufferRegion();
    LargeBufferRegion(const LargeBufferRegion&) = delete;
    LargeBufferRegion& operator=(const LargeBufferRegion&) = delete;

    bool valid() const { return m_base != nullptr; }
    // `bytes` rounded up to whole granules, aligned to a granule, at the
    // lowest address with room; nullptr when there is none.
    void* allocate(size_t bytes);
    bool owns(const void* p) const { return m_base && p >= m_base && p < m_base + m_bytes; }
    // Gives back what allocate(bytes) returned.
    void free(void* p, size_t bytes);

    size_t granules_in_use() const;
    size_t free_ranges() const;  // how fragmented the free space is

private:
    char* m_base = nullptr;
    size_t m_bytes = 0, m_keep_free = 0;
    mutable std::mutex m_mutex;
    std::map<size_t, size_t> m_free;  // first granule -> granules, coalesced
    size_t m_in_use = 0;              // granules
    size_t m_touched = 0;             // bytes from the base that were ever handed out
    size_t m_resident_free = 0;       // bytes free and (roughly) faulted in
};

// The process-wide region (4 GiB of address space); not valid under
// AddressSanitizer, which must see every buffer come from malloc.
LargeBufferRegion& large_buffer_region();

}  // namespace toonkit
