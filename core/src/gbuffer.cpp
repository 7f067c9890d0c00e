// gbuffer.cpp: the channel groups and the G-buffer's planes.
#include "toonkit/gbuffer.h"

#include "toonkit/error.h"

#include <atomic>
#include <limits>
#include <mutex>

namespace toonkit {

namespace {

struct GroupTable {
    std::vector<std::string> groups;
    std::map<std::string, std::vector<std::string>> channels;
};

const GroupTable& group_table() {
    static const GroupTable table = [] {
        GroupTable t;
        const std::vector<std::pair<std::string, std::vector<std::string>>> rows = {
            {"Z", {"Z"}},
            {"N", {"N.X", "N.Y", "N.Z"}},
            {"Nv", {"Nv.X", "Nv.Y", "Nv.Z"}},
            {"albedo", {"albedo.R", "albedo.G", "albedo.B"}},
            {"uv", {"uv.U", "uv.V"}},
            {"id", {"id.object", "id.material"}},
            {"A", {"A"}},
        };
        for (const auto& [group, channels] : rows) {
            t.groups.push_back(group);
            t.channels[group] = channels;
        }
        return t;
    }();
    return table;
}

// Planes handed out by add_group_for_overwrite, kept so that a later frame
// can reuse their pages. A plane is idle when the pool holds its storage's
// only reference (the caller dropped its G-buffer and every copy and numpy
// view of the plane). The pool never holds more than kPoolBytes, so at most
// that much memory outlives the frames that used it.
class PlanePool {
public:
    static constexpr size_t kPoolBytes = size_t(1) << 30;

    Plane take(int width, int height) {
        const size_t bytes = size_t(width) * size_t(height) * sizeof(float);
        bool keep = false;
        {
            std::lock_guard<std::mutex> lock(m_mutex);
            for (size_t i = 0; i < m_planes.size();) {
                Plane& p = m_planes[i];
                // storage() is a copy: one reference is the pool's, one the copy's.
                const bool idle = p.storage().use_count() == 2;
                if (idle && p.width() == width && p.height() == height) {
                    // Pairs with the release of the last other owner, so its
                    // writes happen before the next frame's.
                    std::atomic_thread_fence(std::memory_order_acquire);
                    return p;
                }
                if (idle && (p.width() != width || p.height() != height)) {
                    // A frame of a new size replaces the old size's planes
                    // rather than adding to them.
                    m_bytes -= p.size() * sizeof(float);
                    p = m_planes.back();
                    m_planes.pop_back();
                } else {
                    ++i;
                }
            }
            keep = m_bytes + bytes <= kPoolBytes;
            if (keep) m_bytes += bytes;
        }
        Plane fresh(width, height);
        if (keep) {
            std::lock_guard<std::mutex> lock(m_mutex);
            m_planes.push_back(fresh);
        }
        return fresh;
    }

private:
    std::mutex m_mutex;
    std::vector<Plane> m_planes;
    size_t m_bytes = 0;
};

PlanePool& plane_pool() {
    static PlanePool pool;
    return pool;
}

}  // namespace

const std::vector<std::string>& channel_groups() { return group_table().groups; }

const std::vector<std::string>& channels_of(const std::string& group) {
    const GroupTable& table = group_table();
    auto it = table.channels.find(group);
    if (it == table.channels.end()) {
        std::string known;
        for (const std::string& g : table.groups) known += (known.empty() ? "" : ", ") + g;
        throw Error(located("", "channel group '" + group + "'", "unknown (known groups: " + known + ")"));
    }
    return it->second;
}

bool is_channel_group(const std::string& name) { return group_table().channels.count(name) != 0; }

void GBuffer::add_group(const std::string& group) {
    for (const std::string& channel : channels_of(group)) {
        if (!has(channel)) m_planes.emplace(channel, Plane(m_width, m_height, background_value(channel)));
    }
}

void GBuffer::add_group_for_overwrite(const std::string& group) {
    for (const std::string& channel : channels_of(group)) {
        if (!has(channel)) m_planes.emplace(channel, plane_pool().take(m_width, m_height));
    }
}

bool GBuffer::has_group(const std::string& group) const {
    for (const std::string& channel : channels_of(group)) {
        if (!has(channel)) return false;
    }
    return true;
}

Plane& GBuffer::plane(const std::string& channel) {
    auto it = m_planes.find(channel);
    if (it == m_planes.end()) throw Error(located("", "G-buffer", "no channel '" + channel + "'"));
    return it->second;
}

const Plane& GBuffer::plane(const std::string& channel) const {
    auto it = m_planes.find(channel);
    if (it == m_planes.end()) throw Error(located("", "G-buffer", "no channel '" + channel + "'"));
    return it->second;
}

float GBuffer::background_value(const std::string& channel) {
    return channel == "Z" ? std::numeric_limits<float>::infinity() : 0.0f;
}

}  // namespace toonkit
