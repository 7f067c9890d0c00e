// pixel_pool.cpp: the storage pool of pixel_pool.h.
#include "memory/pixel_pool.h"

#include <atomic>
#include <cstdint>
#include <mutex>
#include <vector>

namespace toonkit {

namespace {

class PixelPool {
public:
    static constexpr size_t kPoolBytes = size_t(1) << 30;
    static constexpr uint64_t kStaleTakes = 256;

    std::shared_ptr<PixelStorage> take(size_t n) {
        const size_t bytes = n * sizeof(float);
        bool keep = false;
        {
            std::lock_guard<std::mutex> lock(m_mutex);
            ++m_takes;
            std::shared_ptr<PixelStorage> found;
            for (size_t i = 0; i < m_entries.size();) {
                Entry& e = m_entries[i];
                // The pool's reference is the only one: nobody can still
                // read or write it.
                const bool idle = e.storage.use_count() == 1;
                if (idle && !found && e.storage->size() == n) {
                    e.last_take = m_takes;
                    found = e.storage;
                    ++i;
                } else if (idle && m_takes - e.last_take > kStaleTakes) {
                    m_bytes -= e.storage->size() * sizeof(float);
                    e = std::move(m_entries.back());
                    m_entries.pop_back();
                } else {
                    ++i;
                }
            }
            if (found) {
                // Pairs with the release of the last other owner's reference,
                // so its writes happen before the taker's.
                std::atomic_thread_fence(std::memory_order_acquire);
                return found;
            }
            keep = m_bytes + bytes <= kPoolBytes;
            if (keep) m_bytes += bytes;
        }
        // Allocated outside the lock: a large allocation can take a while.
        // Its values are left uninitialised, like reused storage's.
        auto fresh = std::make_shared<PixelStorage>(n);
        if (keep) {
            std::lock_guard<std::mutex> lock(m_mutex);
            m_entries.push_back({fresh, m_takes});
        }
        return fresh;
    }

private:
    struct Entry {
        std::shared_ptr<PixelStorage> storage;
        uint64_t last_take = 0;
    };
    std::mutex m_mutex;
    std::vector<Entry> m_entries;
    size_t m_bytes = 0;
    uint64_t m_takes = 0;
};

PixelPool& pixel_pool() {
    static PixelPool pool;
    return pool;
}

}  // namespace

std::shared_ptr<PixelStorage> reusable_storage(size_t n) { return pixel_pool().take(n); }

}  // namespace toonkit
