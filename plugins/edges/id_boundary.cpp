// id_boundary: lines where the object id or the material id changes between
// neighbouring pixels (G-buffer id.object, id.material).
//
// A pixel x is on a boundary when one of its four neighbours n has another id
// (of the kinds chosen by `ids`) and x is the nearer side of that boundary:
//
//     edge(x) = 1  if  some n: id(n) != id(x)  and  (Z(x) < Z(n)  or  Z(x) == Z(n) and id(x) > id(n))
//
// so each boundary is marked once, one pixel wide, on the occluding side (the
// object in front, or the object against the background: Z(n) = +inf there,
// compared, never subtracted), and ties between equal depths go to the larger
// id. Boundaries with the background (id 0) are silhouettes; `background`
// chooses whether they count. Neighbours outside the image are the pixel
// itself (clamped): no line along the frame.
//
// | name | type | default | meaning |
// |------|------|---------|---------|
// | ids | enum | both | object, material, or both |
// | background | bool | true | also mark the boundary between an object and the background |
// | thin | bool | true | centre lines at the line width; false: the marks as a mask |
//
// Reads Z, id. Skipped when no such boundary can exist: one object and
// `ids` = object without background, one material and `ids` = material
// without background.
#include "toonkit/plugin.h"

#include <cmath>
#include <set>

namespace {

using namespace toonkit;

class IdBoundaryEdges final : public EdgeDetector {
public:
    static PluginInfo info() {
        PluginInfo i;
        i.name = "id_boundary";
        i.doc = "object-id and material-id discontinuities, one pixel wide on the nearer side";
        i.params = {
            param_enum("ids", "both", {"object", "material", "both"}, "which ids make a boundary"),
            param_bool("background", true, "also mark boundaries between an object and the background"),
            param_thin(),
        };
        i.radius = 1;
        return i;
    }

    static ChannelSet reads(const Params&) { return {"Z", "id"}; }

    static std::unique_ptr<IdBoundaryEdges> create(const Params& p) {
        const std::string& ids = p.get_string("ids");
        EdgeResponse response;
        if (p.get_bool("thin")) {
            // The marks are 0 or 1: any threshold in (0, 1] traces them all.
            response.strength = true;
            response.threshold = 1.0f;
            response.low = 1.0f;
            response.source = "id_boundary:" + ids;
        }
        return std::make_unique<IdBoundaryEdges>(ids != "material", ids != "object", p.get_bool("background"),
                                                 response);
    }

    IdBoundaryEdges(bool objects, bool materials, bool background, EdgeResponse response)
        : m_objects(objects), m_materials(materials), m_background(background), m_response(std::move(response)) {}

    EdgeResponse response() const override { return m_response; }

    std::optional<std::string> skip_reason(const RenderContext& ctx) const override {
        if (m_background) return std::nullopt;
        std::set<uint32_t> objects, materials;
        for (const Instance& instance : ctx.scene.instances) {
            objects.insert(instance.object_id);
            if (instance.mesh >= ctx.scene.meshes.size()) continue;
            const Mesh& mesh = ctx.scene.meshes[instance.mesh];
            if (mesh.triangle_materials.empty())
                materials.insert(instance.material);
            else
                materials.insert(mesh.triangle_materials.begin(), mesh.triangle_materials.end());
        }
        const bool objects_vary = m_objects && objects.size() > 1;
        const bool materials_vary = m_materials && materials.size() > 1;
        if (!objects_vary && !materials_vary)
            return std::string("ids cannot change: ") + (m_objects ? "one object" : "") +
                   (m_objects && m_materials ? " and " : "") + (m_materials ? "one material" : "") +
                   ", and boundaries with the background are off";
        return std::nullopt;
    }

    void detect(const RenderContext& ctx, const Rect& tile, Plane& out) const override {
        const Plane& z = ctx.frame.depth();
        const Plane& object = ctx.frame.object_id();
        const Plane& material = ctx.frame.material_id();
        const int w = ctx.frame.width(), h = ctx.frame.height();
        const int dx[4] = {1, -1, 0, 0}, dy[4] = {0, 0, 1, -1};
        for (int y = tile.y0; y < tile.y1; ++y) {
            for (int x = tile.x0; x < tile.x1; ++x) {
                const float zx = z.at(x, y);
                float edge = 0.0f;
                if (zx < INFINITY) {
                    for (int k = 0; k < 4 && edge == 0.0f; ++k) {
                        const int nx = x + dx[k], ny = y + dy[k];
                        if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
                        const float zn = z.at(nx, ny);
                        if (!m_background && !(zn < INFINITY)) continue;
                        if (differs(object, m_objects, x, y, nx, ny, zx, zn) ||
                            differs(material, m_materials, x, y, nx, ny, zx, zn))
                            edge = 1.0f;
                    }
                }
                out.at(x, y) = edge;
            }
        }
    }

private:
    // True when ids of this kind differ and (x, y) is the side that draws.
    static bool differs(const Plane& id, bool used, int x, int y, int nx, int ny, float zx, float zn) {
        if (!used) return false;
        const float a = id.at(x, y), b = id.at(nx, ny);
        if (a == b) return false;
        return zx < zn || (zx == zn && a > b);
    }

    bool m_objects, m_materials, m_background;
    EdgeResponse m_response;
};

}  // namespace

TOONKIT_EXPORT_PLUGIN(IdBoundaryEdges)
