// ear_cgal: CGAL 5.5's edge_aware_upsample_point_set (EAR, Huang et al. 2013), then the
// output-size protocol of upsample_util.hpp.
//
// EAR needs oriented normals. The input's own normals are used when it has them; otherwise they
// are estimated with CGAL::jet_estimate_normals over `normal_neighbors` neighbours and oriented
// with CGAL::mst_orient_normals (Hoppe's minimum spanning tree over the same neighbourhoods);
// points the tree cannot orient keep their estimated sign (counted "normals_unoriented").
// EAR is asked for round(ratio * N) points in all (CGAL's number_of_output_points) and returns
// only the points it inserted; the output is the input points followed by the inserted ones,
// which is exactly the target when EAR gets there. CGAL stops after 20 passes even when short:
// then the record's points_short says how many are missing. neighbor_radius_m = 0 lets CGAL pick
// 3 x its average spacing (6 neighbours), as it also does for any radius below that spacing.
// Everything runs sequentially (CGAL::Sequential_tag), so the result is the same on any thread
// count; EAR draws no random numbers. Output fields: the input's. Normals (input with normals
// only): EAR's for inserted points; colours and intensity of an inserted point: its nearest
// input point's. Non-finite input points are ignored.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/edge_aware_upsample_point_set.h>
#include <CGAL/jet_estimate_normals.h>
#include <CGAL/mst_orient_normals.h>
#include <CGAL/property_map.h>

#include <iterator>
#include <tuple>
#include <utility>
#include <vector>

#include "core/error.hpp"
#include "core/knn.hpp"
#include "core/registry.hpp"
#include "methods/upsamplers/upsample_util.hpp"

namespace pcb {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Vector = Kernel::Vector_3;
using PointNormal = std::pair<Point, Vector>;
using Indexed = std::tuple<Point, Vector, size_t>;  // mst_orient_normals reorders its range

Point to_cgal(const Vec3f& p) { return {p.x(), p.y(), p.z()}; }
Vec3f from_cgal(const Point& p) {
    return {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
}
Vec3f from_cgal(const Vector& v) {
    return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
}

// Unit normals for every point of `in`: its own, or estimated and oriented as described above.
std::vector<Vector> oriented_normals(const Cloud& in, int k, Context& ctx) {
    std::vector<Vector> normals(in.size());
    if (in.has_normals()) {
        for (size_t i = 0; i < in.size(); ++i)
            normals[i] = Vector(in.normals[i].x(), in.normals[i].y(), in.normals[i].z());
        return normals;
    }
    std::vector<Indexed> pts;
    pts.reserve(in.size());
    for (size_t i = 0; i < in.size(); ++i) pts.emplace_back(to_cgal(in.points[i]), Vector(), i);
    const auto np = CGAL::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, Indexed>())
                        .normal_map(CGAL::Nth_of_tuple_property_map<1, Indexed>());
    CGAL::jet_estimate_normals<CGAL::Sequential_tag>(pts, static_cast<unsigned>(k), np);
    const auto unoriented = CGAL::mst_orient_normals(pts, static_cast<unsigned>(k), np);
    ctx.counts["normals_unoriented"] = static_cast<double>(std::distance(unoriented, pts.end()));
    for (const auto& t : pts) normals[std::get<2>(t)] = std::get<1>(t);
    return normals;
}

struct EarCgal final : CloudStage {
    double ratio, sharpness_deg, edge_sensitivity, radius;
    int k;
    explicit EarCgal(const Params& p)
        : ratio(p.real("ratio")),
          sharpness_deg(p.real("sharpness_angle_deg")),
          edge_sensitivity(p.real("edge_sensitivity")),
          radius(p.real("neighbor_radius_m")),
          k(static_cast<int>(p.integer("normal_neighbors"))) {}

    Cloud apply(const Cloud& input, Context& ctx) const override {
        if (input.empty()) throw Error("ear_cgal: empty input cloud");
        const Cloud in = finite_points(input);
        if (in.size() < 7)  // CGAL's average spacing needs 6 neighbours
            throw Error("ear_cgal: fewer than 7 finite input points");
        const size_t target = upsample_target(in, ratio);
        if (target <= in.size()) return fit_to_target(in, target, ctx, "ear_cgal");

        const std::vector<Vector> normals = oriented_normals(in, k, ctx);
        std::vector<PointNormal> pts(in.size());
        for (size_t i = 0; i < in.size(); ++i) pts[i] = {to_cgal(in.points[i]), normals[i]};
        std::vector<PointNormal> inserted;
        CGAL::edge_aware_upsample_point_set<CGAL::Sequential_tag>(
            pts, std::back_inserter(inserted),
            CGAL::parameters::point_map(CGAL::First_of_pair_property_map<PointNormal>())
                .normal_map(CGAL::Second_of_pair_property_map<PointNormal>())
                .sharpness_angle(sharpness_deg)
                .edge_sensitivity(edge_sensitivity)
                .neighbor_radius(radius)
                .number_of_output_points(target));

        Cloud out = in;
        const KdTree tree(in.points);
        for (const auto& [p, n] : inserted) {
            const Vec3f q = from_cgal(p);
            out.push_from(in, tree.nearest(q));
            out.points.back() = q;
            if (in.has_normals()) out.normals.back() = from_cgal(n).normalized();
        }
        return fit_to_target(std::move(out), target, ctx, "ear_cgal");
    }
};

PCB_REGISTER_UPSAMPLER(
    "ear_cgal", EarCgal, 1,
    "CGAL edge-aware upsampling (EAR, Huang et al. 2013); normals estimated when absent",
    ratio_param(),
    param("sharpness_angle_deg", 30.0, in_range(0.0, 90.0),
          "CGAL sharpness_angle: larger keeps sharper edges (CGAL's default 30)", "deg"),
    param("edge_sensitivity", 1.0, in_range(0.0, 1.0),
          "CGAL edge_sensitivity: larger puts more points near edges (CGAL's default 1; on "
          "noisy inputs 1 can take minutes for 2048 points, 0 about a second)"),
    param("neighbor_radius_m", 0.0, at_least(0.0),
          "CGAL neighbor_radius; 0 (or below the average spacing) = 3 x the average spacing", "m"),
    param("normal_neighbors", 18, in_range(6, 200),
          "input without normals: neighbours of the jet normal fit and of the MST orientation"));

}  // namespace
}  // namespace pcb
