// Conversions between pcb::Cloud and PCL clouds. Include only from adapter .cpp files: PCL
// headers are slow to compile.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "core/types.hpp"

namespace pcb {

/// Positions, normals (zero when absent) and colours (black when absent).
pcl::PointCloud<pcl::PointXYZRGBNormal>::Ptr to_pcl_rgb_normal(const Cloud& cloud);
/// Positions, normals (zero when absent) and intensity (zero when absent).
pcl::PointCloud<pcl::PointXYZINormal>::Ptr to_pcl_i_normal(const Cloud& cloud);
pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl_xyz(const Cloud& cloud);

/// Back to pcb::Cloud, keeping only the fields `like` carries.
Cloud from_pcl(const pcl::PointCloud<pcl::PointXYZRGBNormal>& pc, const Cloud& like);
Cloud from_pcl(const pcl::PointCloud<pcl::PointXYZINormal>& pc, const Cloud& like);
Cloud from_pcl(const pcl::PointCloud<pcl::PointXYZ>& pc);

}  // namespace pcb
