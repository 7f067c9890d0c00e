// toonkit/centre_lines.h: an image-space detector's strength made into centre
// lines, polylines one per edge that the compositor draws at the line width
// and the SVG holds (docs/design.md, "Centre lines").
//
// A detector's strength is two to five pixels wide across an edge, and a
// step between two surfaces gives a band on each side of it. Centre lines
// take, in order:
//   1. non-maximum suppression across the edge: a pixel stays when its
//      strength is at least that of both neighbours across, in one of four
//      directions: the strength's strongest downward curvature (its 3x3
//      Hessian), or off a ridge its gradient. The test is not strict, so a
//      plateau (a step's two sides, a saturated response) stays whole and
//      step 3 finds its middle;
//   2. hysteresis: of what stays, the 8-connected pieces holding a pixel of
//      strength >= high, down to the pixels of strength >= low;
//   3. thinning to one pixel (Zhang-Suen's two directional sub-passes,
//      each point removed only while it is simple, then the simple points
//      left along staircases), so both sides of a discontinuity become one
//      line through its middle;
//   4. tracing: 8-connected chains between end points and junctions, closed
//      loops as closed chains, spurs up to `spur_px` long cut off; junction
//      pixels that touch are one junction (a knot), whose chains all end at
//      the mean of its pixel centres;
//   5. sub-pixel positions: each chain point moves along the chain's normal
//      to the centroid of the strength sampled at -2..2 px across it
//      (bilinear), over the samples that fall monotonically from the middle
//      and stay >= low;
//   6. Douglas-Peucker simplification at `simplify_px`;
//   7. gaps: two free ends of different lines at most `gap_px` apart, each
//      pointing at the other within 30 degrees, are joined, closest first
//      (an edge whose strength wavers about `low` would be dashes).
// Points are in the plane's pixel coordinates (pixel centres at +0.5), as
// object-space polylines.
#pragma once

#include "toonkit/image.h"
#include "toonkit/lines.h"

#include <cstdint>
#include <vector>

namespace toonkit {

struct CentreLineOptions {
    float high = 1.0f;          // strength that starts a line (> 0)
    float low = 0.5f;           // strength down to which it goes on, in (0, high]
    float simplify_px = 0.25f;  // Douglas-Peucker tolerance, pixels of the plane
    float spur_px = 2.0f;       // branches from a junction to an end up to this long are cut
    float gap_px = 3.0f;        // free ends this close, pointing at each other, are joined (0: never)
};

struct CentreLineStats {
    int64_t candidates = 0;  // pixels >= low
    int64_t kept = 0;        // after suppression and hysteresis
    int64_t centre = 0;      // after thinning
    int64_t spurs_cut = 0;
    int64_t gaps_joined = 0;
};

// The centre lines of `strength` (values >= 0, finite). `kind` is given to
// every polyline. `regions`, when given, are the disjoint rects where the
// strength can be above 0 (the tiles the detector ran on); empty: the whole
// plane. Throws toonkit::Error on bad options.
std::vector<Polyline> centre_lines(const Plane& strength, const CentreLineOptions& options,
                                   const std::string& kind = "", CentreLineStats* stats = nullptr,
                                   const std::vector<Rect>& regions = {});

// The threshold "auto" sets (docs/design.md, "Automatic thresholds"): Otsu's
// threshold of the strength over the covered pixels (`depth` finite) of even
// row and column, the histogram over [0, the 99.9th percentile]. 0 when no
// such pixel has a strength above 0. `regions` as for centre_lines(): every covered pixel
// must lie in one (the tiles with geometry do); empty: the whole plane.
float otsu_threshold(const Plane& strength, const Plane& depth, const std::vector<Rect>& regions = {});

}  // namespace toonkit
