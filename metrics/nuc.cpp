// NUC, the normalized uniformity coefficient of PU-Net (docs/metrics.md "NUC"), with Euclidean
// disks.
//   1. project every output point onto the mesh (closest point, BVH);
//   2. draw D disk centres uniformly on the mesh (area-weighted triangle, uniform barycentric);
//   3. r = sqrt(A p / pi); n_i = projected points within Euclidean distance r of centre i that lie
//      on the centre's connected component of the mesh (other components are unreachable);
//   4. density_i = n_i / (N p); NUC = population std of density_i over the disks (pooled over the
//      disks of every shape of a table cell with the `pooled` aggregate).
#include <array>
#include <cmath>
#include <map>
#include <numeric>

#include "core/error.hpp"
#include "core/hash.hpp"
#include "core/knn.hpp"
#include "datasets/sampling.hpp"
#include "metrics/cache.hpp"
#include "metrics/pooling.hpp"

namespace pcb {
namespace {

// Connected component of every triangle: triangles sharing a vertex are connected, where
// vertices at the same position count as one (meshes written one vertex per face, seams).
std::vector<int32_t> triangle_components(const Mesh& mesh) {
    std::map<std::array<float, 3>, int32_t> welded;
    std::vector<int32_t> canonical(mesh.vertices.size());
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
        const auto& v = mesh.vertices[i];
        canonical[i] =
            welded.emplace(std::array<float, 3>{v.x(), v.y(), v.z()}, static_cast<int32_t>(i))
                .first->second;
    }
    std::vector<int32_t> parent(mesh.vertices.size());
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    for (const auto& t : mesh.triangles) {
        const int32_t a = find(canonical[t[0]]);
        parent[find(canonical[t[1]])] = a;
        parent[find(canonical[t[2]])] = a;
    }
    std::vector<int32_t> out;
    out.reserve(mesh.triangles.size());
    for (const auto& t : mesh.triangles) out.push_back(find(canonical[t[0]]));
    return out;
}

std::map<std::string, double> nuc(const MetricInput& in, const Params& params) {
    const double p = params.real("p");
    const auto disks = static_cast<size_t>(params.integer("disks"));
    const auto on_mesh = pred_on_mesh(in, "nuc");  // also checks P and the mesh
    const Mesh& mesh = *in.mesh;
    const std::vector<int32_t> component = triangle_components(mesh);
    std::vector<Vec3f> projected;
    projected.reserve(on_mesh->size());
    for (const auto& s : *on_mesh) projected.push_back(s.point.cast<float>());
    const KdTree tree(projected);

    std::mt19937_64 rng(derive_seed(in.seed, "nuc"));
    std::vector<int32_t> centre_triangle;
    const Cloud centres = sample_surface_uniform(mesh, disks, rng, false, &centre_triangle);
    const double r = std::sqrt(mesh.area() * p / M_PI);
    const double expected = static_cast<double>(projected.size()) * p;
    std::vector<double> density(disks);
    for (size_t i = 0; i < disks; ++i) {
        size_t n = 0;
        const int32_t comp = component[centre_triangle[i]];
        for (size_t j : tree.within(centres.points[i], r))
            n += component[(*on_mesh)[j].triangle] == comp;
        density[i] = static_cast<double>(n) / expected;
    }
    const std::string name = "nuc@" + json(p).dump();
    add_pool_stats(in, name, moment_stats(density));
    return {{name, population_std(density)}};
}

PCB_REGISTER_METRIC(
    "nuc", nuc, 1,
    "normalized uniformity coefficient (PU-Net) with Euclidean disks of area share p on the mesh, "
    "D seeded uniform centres, points projected onto the mesh first; reported as nuc@p",
    params(param("p", 0.002, in_open_closed(0.0, 1.0), "disk area as a share of the mesh area"),
           param("disks", 9000, at_least(1), "number of disks D", "disks")),
    output("nuc", Direction::lower, "", "population std of the disk densities").pooled(pool_std));

}  // namespace
}  // namespace pcb
