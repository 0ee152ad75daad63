#include "methods/common/normals.hpp"

#include <pcl/features/normal_3d_omp.h>

#include <algorithm>
#include <limits>

#include "core/convert_pcl.hpp"
#include "core/error.hpp"

namespace pcb {

std::vector<Vec3f> estimate_normals(const Cloud& cloud, const NormalOptions& options, int threads) {
    if (!(options.radius_m > 0.0)) throw Error("normals: radius_m must be > 0");
    const auto pc = to_pcl_xyz(cloud);
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(
        static_cast<unsigned>(std::max(1, threads)));
    ne.setInputCloud(pc);
    ne.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    ne.setRadiusSearch(options.radius_m);
    ne.setViewPoint(options.viewpoint.x(), options.viewpoint.y(), options.viewpoint.z());
    pcl::PointCloud<pcl::Normal> out;
    ne.compute(out);
    std::vector<Vec3f> normals(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i)
        normals[i] = Vec3f(out[i].normal_x, out[i].normal_y, out[i].normal_z);
    return normals;
}

std::vector<Vec3f> normals_for(const Cloud& cloud, const NormalOptions& options, int threads) {
    return cloud.has_normals() ? cloud.normals : estimate_normals(cloud, options, threads);
}

}  // namespace pcb
