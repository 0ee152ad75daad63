#include "core/convert_pcl.hpp"

namespace pcb {

pcl::PointCloud<pcl::PointXYZRGBNormal>::Ptr to_pcl_rgb_normal(const Cloud& cloud) {
    auto pc = std::make_shared<pcl::PointCloud<pcl::PointXYZRGBNormal>>();
    pc->resize(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i) {
        auto& p = (*pc)[i];
        p.x = cloud.points[i].x(), p.y = cloud.points[i].y(), p.z = cloud.points[i].z();
        const Vec3f n = cloud.has_normals() ? cloud.normals[i] : Vec3f::Zero();
        p.normal_x = n.x(), p.normal_y = n.y(), p.normal_z = n.z();
        const Rgb8 c = cloud.has_colors() ? cloud.colors[i] : Rgb8{};
        p.r = c.r, p.g = c.g, p.b = c.b, p.a = 255;
    }
    return pc;
}

pcl::PointCloud<pcl::PointXYZINormal>::Ptr to_pcl_i_normal(const Cloud& cloud) {
    auto pc = std::make_shared<pcl::PointCloud<pcl::PointXYZINormal>>();
    pc->resize(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i) {
        auto& p = (*pc)[i];
        p.x = cloud.points[i].x(), p.y = cloud.points[i].y(), p.z = cloud.points[i].z();
        const Vec3f n = cloud.has_normals() ? cloud.normals[i] : Vec3f::Zero();
        p.normal_x = n.x(), p.normal_y = n.y(), p.normal_z = n.z();
        p.intensity = cloud.has_intensity() ? cloud.intensity[i] : 0.f;
    }
    return pc;
}

pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl_xyz(const Cloud& cloud) {
    auto pc = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    pc->resize(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i)
        (*pc)[i] = pcl::PointXYZ(cloud.points[i].x(), cloud.points[i].y(), cloud.points[i].z());
    return pc;
}

namespace {
template <class P>
void copy_xyz_normal(const pcl::PointCloud<P>& pc, bool normals, Cloud& out) {
    out.points.reserve(pc.size());
    for (const auto& p : pc) {
        out.points.emplace_back(p.x, p.y, p.z);
        if (normals) out.normals.emplace_back(p.normal_x, p.normal_y, p.normal_z);
    }
}
}  // namespace

Cloud from_pcl(const pcl::PointCloud<pcl::PointXYZRGBNormal>& pc, const Cloud& like) {
    Cloud out;
    copy_xyz_normal(pc, like.has_normals(), out);
    if (like.has_colors())
        for (const auto& p : pc) out.colors.push_back(Rgb8{p.r, p.g, p.b});
    return out;
}

Cloud from_pcl(const pcl::PointCloud<pcl::PointXYZINormal>& pc, const Cloud& like) {
    Cloud out;
    copy_xyz_normal(pc, like.has_normals(), out);
    if (like.has_intensity())
        for (const auto& p : pc) out.intensity.push_back(p.intensity);
    return out;
}

Cloud from_pcl(const pcl::PointCloud<pcl::PointXYZ>& pc) {
    Cloud out;
    out.points.reserve(pc.size());
    for (const auto& p : pc) out.points.emplace_back(p.x, p.y, p.z);
    return out;
}

}  // namespace pcb
