#include "methods/descriptors/descriptor_common.hpp"

#include <cmath>

#include "core/error.hpp"
#include "methods/common/normals.hpp"

namespace pcb {

void check_describe_input(const std::string& method, const Cloud& cloud, const Keypoints& kp) {
    if (cloud.empty()) throw Error(method + ": empty input cloud");
    cloud.check(method + " input");
    if (kp.source_index.size() != kp.size())
        throw Error(method + ": keypoints have " + std::to_string(kp.size()) + " points but " +
                    std::to_string(kp.source_index.size()) + " source indices");
    for (const int64_t s : kp.source_index)
        if (s < -1 || s >= static_cast<int64_t>(cloud.size()))
            throw Error(method + ": keypoint source_index " + std::to_string(s) +
                        " is outside the cloud of " + std::to_string(cloud.size()) + " points");
}

bool is_finite(const Vec3f& v) { return v.allFinite(); }

std::vector<Vec3f> unit_normals(const Cloud& cloud, double normal_radius_m, int threads) {
    std::vector<Vec3f> normals = normals_for(cloud, NormalOptions{normal_radius_m}, threads);
    const Vec3f nan = Vec3f::Constant(std::numeric_limits<float>::quiet_NaN());
    for (auto& n : normals) {
        const float norm = n.norm();
        n = (is_finite(n) && norm > 0.0f) ? Vec3f(n / norm) : nan;
    }
    return normals;
}

std::vector<int64_t> surface_indices(const Cloud& cloud, const std::vector<Vec3f>* normals) {
    std::vector<int64_t> of_input(cloud.size(), -1);
    int64_t next = 0;
    for (size_t i = 0; i < cloud.size(); ++i)
        if (is_finite(cloud.points[i]) && (!normals || is_finite((*normals)[i])))
            of_input[i] = next++;
    return of_input;
}

Surface make_surface(const Cloud& cloud, const std::vector<Vec3f>* normals) {
    Surface s;
    s.xyz = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    if (normals) s.normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
    s.of_input = surface_indices(cloud, normals);
    for (size_t i = 0; i < cloud.size(); ++i) {
        if (s.of_input[i] < 0) continue;
        const Vec3f& p = cloud.points[i];
        s.xyz->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
        if (normals) {
            const Vec3f& n = (*normals)[i];
            s.normals->push_back(pcl::Normal(n.x(), n.y(), n.z()));
        }
    }
    s.tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
    if (!s.xyz->empty()) s.tree->setInputCloud(s.xyz);
    return s;
}

std::vector<int64_t> keypoint_surface_index(const Surface& surface, const Keypoints& kp) {
    std::vector<int64_t> out(kp.size(), -1);
    if (surface.size() == 0) return out;
    for (size_t k = 0; k < kp.size(); ++k) {
        if (!is_finite(kp.points[k])) continue;
        const int64_t src = kp.source_index[k];
        if (src >= 0) {
            out[k] = surface.of_input[static_cast<size_t>(src)];
            continue;
        }
        // Not an input point: the nearest surface point lends it its normal (and, where a
        // describer needs an input point, its position).
        pcl::Indices idx(1);
        std::vector<float> sq(1);
        const pcl::PointXYZ q(kp.points[k].x(), kp.points[k].y(), kp.points[k].z());
        if (surface.tree->nearestKSearch(q, 1, idx, sq) == 1) out[k] = idx[0];
    }
    return out;
}

int count_within(const Surface& surface, const Vec3f& p, double radius_m) {
    if (surface.size() == 0) return 0;
    pcl::Indices idx;
    std::vector<float> sq;
    return surface.tree->radiusSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), radius_m, idx, sq);
}

Features nan_features(const std::string& method, int dim, size_t rows) {
    Features f;
    f.descriptor = method;
    f.dim = dim;
    f.data.assign(rows * static_cast<size_t>(dim), std::numeric_limits<float>::quiet_NaN());
    return f;
}

pcl::PointCloud<pcl::PointXYZ>::Ptr keypoint_cloud(const Keypoints& kp,
                                                   const std::vector<size_t>& which) {
    auto pc = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (const size_t k : which)
        pc->push_back(pcl::PointXYZ(kp.points[k].x(), kp.points[k].y(), kp.points[k].z()));
    return pc;
}

std::vector<size_t> described_keypoints(const std::vector<int64_t>& surface_index) {
    std::vector<size_t> which;
    for (size_t k = 0; k < surface_index.size(); ++k)
        if (surface_index[k] >= 0) which.push_back(k);
    return which;
}

void nan_zero_rows(Features& out) {
    const auto dim = static_cast<size_t>(out.dim);
    for (size_t r = 0; r < out.size(); ++r) {
        float* row = out.data.data() + r * dim;
        bool zero = true;
        for (size_t d = 0; d < dim && zero; ++d) zero = row[d] == 0.0f;
        if (zero)
            for (size_t d = 0; d < dim; ++d) row[d] = std::numeric_limits<float>::quiet_NaN();
    }
}

void nan_incomplete_rows(Features& out) {
    const auto dim = static_cast<size_t>(out.dim);
    for (size_t r = 0; r < out.size(); ++r) {
        float* row = out.data.data() + r * dim;
        bool finite = true;
        for (size_t d = 0; d < dim && finite; ++d) finite = std::isfinite(row[d]);
        if (!finite)
            for (size_t d = 0; d < dim; ++d) row[d] = std::numeric_limits<float>::quiet_NaN();
    }
}

}  // namespace pcb
