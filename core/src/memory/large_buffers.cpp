// large_buffers.cpp: the region of large_buffers.h, and image.h's
// allocate_large_buffer and free_large_buffer.
#include "memory/large_buffers.h"

#include "toonkit/image.h"

#include <sys/mman.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <new>

namespace toonkit {

namespace {

constexpr size_t kHugePage = size_t(2) << 20;
// Outside the region, buffers from this size go on huge pages of their own.
constexpr size_t kOwnHugePagesFrom = size_t(1) << 20;

size_t round_up(size_t n, size_t to) { return (n + to - 1) / to * to; }

}  // namespace

LargeBufferRegion::LargeBufferRegion(size_t bytes, size_t keep_free_bytes) : m_keep_free(keep_free_bytes) {
    bytes = round_up(bytes, kHugePage);
    if (bytes == 0) return;
    // Address space only (MAP_NORESERVE): pages exist once touched. Mapped
    // 2 MiB more than asked, then trimmed to a 2 MiB-aligned base, so that
    // every aligned 2 MiB of it can be one huge page.
    void* p = mmap(nullptr, bytes + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE,
                   -1, 0);
    if (p == MAP_FAILED) return;
    char* raw = static_cast<char*>(p);
    char* base = reinterpret_cast<char*>(round_up(reinterpret_cast<uintptr_t>(raw), kHugePage));
    if (base > raw) munmap(raw, size_t(base - raw));
    if (char* end = raw + bytes + kHugePage; end > base + bytes) munmap(base + bytes, size_t(end - (base + bytes)));
    madvise(base, bytes, MADV_HUGEPAGE);  // a hint: without it, 4 KiB pages
    m_base = base;
    m_bytes = bytes;
    m_free[0] = bytes / kGranule;
}

LargeBufferRegion::~LargeBufferRegion() {
    if (m_base) munmap(m_base, m_bytes);
}

void* LargeBufferRegion::allocate(size_t bytes) {
    if (!m_base) return nullptr;
    const size_t want = std::max<size_t>(1, (bytes + kGranule - 1) / kGranule);
    std::lock_guard<std::mutex> lock(m_mutex);
    for (auto it = m_free.begin(); it != m_free.end(); ++it) {
        if (it->second < want) continue;
        const size_t first = it->first;
        if (it->second == want) {
            m_free.erase(it);
        } else {
            auto node = m_free.extract(it);
            node.key() += want;
            node.mapped() -= want;
            m_free.insert(std::move(node));
        }
        m_in_use += want;
        const size_t begin = first * kGranule, end = begin + want * kGranule;
        // The part below the touched mark was (roughly) resident and free.
        const size_t resident = m_touched > begin ? std::min(m_touched, end) - begin : 0;
        m_resident_free -= std::min(m_resident_free, resident);
        m_touched = std::max(m_touched, end);
        return m_base + begin;
    }
    return nullptr;
}

void LargeBufferRegion::free(void* p, size_t bytes) {
    const size_t first = size_t(static_cast<char*>(p) - m_base) / kGranule;
    const size_t count = std::max<size_t>(1, (bytes + kGranule - 1) / kGranule);
    std::lock_guard<std::mutex> lock(m_mutex);
    m_in_use -= count;
    // Past the budget of kept memory, the range goes back to the kernel; this
    // happens while the range is still the caller's, before another thread
    // can take it (and have its contents dropped).
    if (m_resident_free + count * kGranule > m_keep_free)
        madvise(p, count * kGranule, MADV_DONTNEED);
    else
        m_resident_free += count * kGranule;
    size_t start = first, length = count;
    auto next = m_free.lower_bound(first);
    if (next != m_free.begin()) {
        auto prev = std::prev(next);
        if (prev->first + prev->second == first) {
            start = prev->first;
            length += prev->second;
            m_free.erase(prev);
        }
    }
    if (next != m_free.end() && first + count == next->first) {
        length += next->second;
        m_free.erase(next);
    }
    m_free[start] = length;
}

size_t LargeBufferRegion::granules_in_use() const {
    std::lock_guard<std::mutex> lock(m_mutex);
    return m_in_use;
}

size_t LargeBufferRegion::free_ranges() const {
    std::lock_guard<std::mutex> lock(m_mutex);
    return m_free.size();
}

LargeBufferRegion& large_buffer_region() {
#if defined(__SANITIZE_ADDRESS__)
    constexpr bool kUseRegion = false;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
    constexpr bool kUseRegion = false;
#else
    constexpr bool kUseRegion = true;
#endif
#else
    constexpr bool kUseRegion = true;
#endif
    // Never destroyed: a buffer freed during static destruction finds it in place.
    static LargeBufferRegion* region =
        new LargeBufferRegion(kUseRegion ? size_t(4) << 30 : 0, size_t(256) << 20);
    return *region;
}

void* allocate_large_buffer(size_t bytes) {
    if (void* p = large_buffer_region().allocate(bytes)) return p;
    // No region (or no room in it): the C library's memory, 2 MiB-aligned
    // and marked for huge pages when large, faulted in in one call when not.
    if (bytes >= kOwnHugePagesFrom) {
        const size_t rounded = round_up(bytes, kHugePage);
        void* p = std::aligned_alloc(kHugePage, rounded);
        if (!p) throw std::bad_alloc();
        madvise(p, rounded, MADV_HUGEPAGE);
        return p;
    }
    void* p = std::malloc(bytes ? bytes : 1);
    if (!p) throw std::bad_alloc();
    prefault_pages(p, bytes);
    return p;
}

void free_large_buffer(void* p, size_t bytes) noexcept {
    if (!p) return;
    LargeBufferRegion& region = large_buffer_region();
    if (region.owns(p))
        region.free(p, bytes);
    else
        std::free(p);
}

}  // namespace toonkit
