#include "core/types.hpp"

#include "core/error.hpp"

namespace pcb {

void Cloud::push_from(const Cloud& other, size_t i) {
    points.push_back(other.points[i]);
    if (other.has_normals()) normals.push_back(other.normals[i]);
    if (other.has_colors()) colors.push_back(other.colors[i]);
    if (other.has_intensity()) intensity.push_back(other.intensity[i]);
}

std::vector<size_t> finite_indices(const Cloud& cloud) {
    std::vector<size_t> index;
    index.reserve(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i)
        if (cloud.points[i].allFinite()) index.push_back(i);
    return index;
}

Cloud finite_points(const Cloud& cloud, std::vector<size_t>* index) {
    const std::vector<size_t> finite = finite_indices(cloud);
    Cloud out = cloud.empty_like(finite.size());
    for (size_t i : finite) out.push_from(cloud, i);
    if (index) *index = finite;
    return out;
}

Cloud Cloud::empty_like(size_t reserve) const {
    Cloud out;
    out.points.reserve(reserve);
    if (has_normals()) out.normals.reserve(reserve);
    if (has_colors()) out.colors.reserve(reserve);
    if (has_intensity()) out.intensity.reserve(reserve);
    return out;
}

void Cloud::check(const std::string& where) const {
    auto field = [&](size_t n, const char* name) {
        if (n != 0 && n != points.size())
            throw Error(where + ": field '" + name + "' has " + std::to_string(n) +
                        " entries for " + std::to_string(points.size()) + " points");
    };
    field(normals.size(), "normals");
    field(colors.size(), "colors");
    field(intensity.size(), "intensity");
}

double Mesh::area() const {
    double total = 0.0;
    for (const auto& t : triangles) {
        const Vec3d a = vertices[t[0]].cast<double>();
        const Vec3d b = vertices[t[1]].cast<double>();
        const Vec3d c = vertices[t[2]].cast<double>();
        total += 0.5 * (b - a).cross(c - a).norm();
    }
    return total;
}

void Mesh::check(const std::string& where) const {
    const auto n = static_cast<int64_t>(vertices.size());
    for (size_t i = 0; i < triangles.size(); ++i)
        for (int32_t v : triangles[i])
            if (v < 0 || v >= n)
                throw Error(where + ": triangle " + std::to_string(i) + " uses vertex " +
                            std::to_string(v) + " but there are " + std::to_string(n) +
                            " vertices");
}

}  // namespace pcb
