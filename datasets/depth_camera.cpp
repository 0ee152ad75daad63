#include "datasets/depth_camera.hpp"

#include <cmath>
#include <thread>

#include "core/error.hpp"
#include "core/hash.hpp"
#include "core/random.hpp"

namespace pcb {

namespace {

constexpr double kDeg = M_PI / 180.0;

// What every pinhole sensor derives from a hit: the world point, the camera-facing normal in the
// camera frame, the colour, and the cosine of the incidence angle.
struct PixelHit {
    bool valid = false;
    double t = 0;
    Vec3f normal_cam = Vec3f::Zero();
    Rgb8 colour;
    double cos_incidence = 0;
};

std::vector<PixelHit> resolve_hits(const Scene& scene, const std::vector<Hit>& hits,
                                   const std::vector<Vec3f>& dirs, const Pose& T_world_cam) {
    const Eigen::Matrix3f R = T_world_cam.rotation().cast<float>();
    const Vec3f origin = T_world_cam.translation().cast<float>();
    std::vector<PixelHit> out(hits.size());
    for (size_t i = 0; i < hits.size(); ++i) {
        const Hit& h = hits[i];
        if (!h.hit()) continue;
        PixelHit& p = out[i];
        p.valid = true;
        p.t = h.t;
        const Vec3f dir_world = R * dirs[i];
        const Vec3f point_world = origin + h.t * dir_world;
        p.colour = scene.colour_at(h.triangle, point_world);
        Vec3f n = R.transpose() * h.normal;
        const Vec3f ray = dirs[i].normalized();
        if (n.dot(ray) > 0) n = -n;
        p.normal_cam = n;
        p.cos_incidence = std::abs(static_cast<double>(n.dot(ray)));
    }
    return out;
}

void push_point(Cloud& c, const Vec3f& p, const Vec3f& n, const Rgb8& colour, bool normals) {
    c.points.push_back(p);
    if (normals) c.normals.push_back(n);
    c.colors.push_back(colour);
}

// The Kinect effects of DepthCameraModel that are off by default: border columns, the
// projector's shadow (a second cast from the projector to every returning point), dropouts on
// dark surfaces and at grazing incidence (drawn in pixel order from their own streams).
void apply_kinect_effects(const RayCaster& caster, const DepthCameraModel& m,
                          const Pose& T_world_cam, const std::vector<Vec3f>& dirs,
                          std::vector<PixelHit>& px, uint64_t seed, int threads) {
    const int W = m.camera.width, H = m.camera.height;
    if (m.invalid_left_px > 0 || m.invalid_right_px > 0)
        for (int v = 0; v < H; ++v)
            for (int u = 0; u < W; ++u)
                if (u < m.invalid_left_px || u >= W - m.invalid_right_px)
                    px[static_cast<size_t>(v) * W + u].valid = false;
    if (m.projector_baseline_m != 0) {
        const Eigen::Matrix3f R = T_world_cam.rotation().cast<float>();
        const Vec3f origin = T_world_cam.translation().cast<float>();
        const Vec3f projector =
            origin + R * Vec3f(static_cast<float>(m.projector_baseline_m), 0.f, 0.f);
        std::vector<Ray> rays;
        std::vector<size_t> which;
        for (size_t i = 0; i < px.size(); ++i) {
            if (!px[i].valid) continue;
            const Vec3f point = origin + static_cast<float>(px[i].t) * (R * dirs[i]);
            rays.push_back({projector, point - projector});  // t = 1 at the point
            which.push_back(i);
        }
        const auto lit = caster.cast(rays, threads);
        for (size_t k = 0; k < rays.size(); ++k) {
            PixelHit& p = px[which[k]];
            // Blocked: the projector's ray meets a surface more than 0.1 mm before the point.
            const float len = rays[k].dir.norm();
            const bool blocked = lit[k].hit() && (1.f - lit[k].t) * len > 1e-4f;
            // Back-lit: the surface faces the camera but not the projector.
            const Vec3f to_projector_cam = R.transpose() * (-rays[k].dir);
            p.valid = !blocked && p.normal_cam.dot(to_projector_cam) > 0;
        }
    }
    if (m.dark_dropout > 0) {
        if (!(m.dark_threshold > 0)) throw Error("depth camera: dark_threshold must be positive");
        std::mt19937_64 rng(derive_seed(seed, "dark_dropout"));
        for (auto& p : px) {
            if (!p.valid) continue;
            const double brightness = (p.colour.r + p.colour.g + p.colour.b) / (3.0 * 255.0);
            const double chance =
                m.dark_dropout * std::max(0.0, 1.0 - brightness / m.dark_threshold);
            if (uniform01(rng) < chance) p.valid = false;
        }
    }
    if (m.grazing_dropout_deg < m.max_incidence_deg) {
        std::mt19937_64 rng(derive_seed(seed, "grazing_dropout"));
        for (auto& p : px) {
            if (!p.valid) continue;
            const double deg = std::acos(std::min(1.0, p.cos_incidence)) / kDeg;
            const double chance =
                (deg - m.grazing_dropout_deg) / (m.max_incidence_deg - m.grazing_dropout_deg);
            if (uniform01(rng) < chance) p.valid = false;
        }
    }
}

}  // namespace

PinholeCamera PinholeCamera::scaled(double s) const {
    if (!(s > 0)) throw Error("camera: the image scale must be positive");
    PinholeCamera c;
    c.width = std::max(1, static_cast<int>(std::lround(width * s)));
    c.height = std::max(1, static_cast<int>(std::lround(height * s)));
    c.fx = fx * c.width / width;
    c.fy = fy * c.height / height;
    c.cx = (cx + 0.5) * c.width / width - 0.5;
    c.cy = (cy + 0.5) * c.height / height - 0.5;
    return c;
}

std::vector<Hit> cast_pinhole(const RayCaster& caster, const PinholeCamera& cam,
                              const Pose& T_world_cam, int threads, std::vector<Vec3f>* dirs_cam) {
    const Eigen::Matrix3f R = T_world_cam.rotation().cast<float>();
    const Vec3f origin = T_world_cam.translation().cast<float>();
    std::vector<Ray> rays;
    rays.reserve(static_cast<size_t>(cam.width) * cam.height);
    std::vector<Vec3f> dirs;
    dirs.reserve(rays.capacity());
    for (int v = 0; v < cam.height; ++v)
        for (int u = 0; u < cam.width; ++u) {
            const Vec3f d(static_cast<float>((u - cam.cx) / cam.fx),
                          static_cast<float>((v - cam.cy) / cam.fy), 1.f);
            dirs.push_back(d);
            rays.push_back({origin, R * d});
        }
    auto hits = caster.cast(rays, threads);
    if (dirs_cam) *dirs_cam = std::move(dirs);
    return hits;
}

Scan scan_depth_camera(const Scene& scene, const RayCaster& caster, const DepthCameraModel& m,
                       const Pose& T_world_cam, uint64_t seed, int threads) {
    if (!(m.min_range_m >= 0 && m.max_range_m > m.min_range_m))
        throw Error("depth camera: need 0 <= min_range_m < max_range_m");
    if (m.noise && !(m.baseline_m > 0 && m.disparity_step_px >= 0))
        throw Error("depth camera: the baseline must be positive and the disparity step >= 0");
    const PinholeCamera& cam = m.camera;
    std::vector<Vec3f> dirs;
    const auto hits = cast_pinhole(caster, cam, T_world_cam, threads, &dirs);
    auto px = resolve_hits(scene, hits, dirs, T_world_cam);
    const double cos_max = std::cos(m.max_incidence_deg * kDeg);
    for (auto& p : px)
        if (p.valid && (p.t < m.min_range_m || p.t > m.max_range_m || p.cos_incidence < cos_max))
            p.valid = false;
    apply_kinect_effects(caster, m, T_world_cam, dirs, px, seed, threads);

    std::mt19937_64 noise_rng(derive_seed(seed, "depth_noise"));
    std::mt19937_64 flying_rng(derive_seed(seed, "flying_pixels"));
    const double fb = cam.fx * m.baseline_m;
    Scan scan;
    const size_t reserve = px.size();
    scan.cloud.points.reserve(reserve);
    scan.cloud.colors.reserve(reserve);
    scan.truth.points.reserve(reserve);
    scan.truth.normals.reserve(reserve);
    scan.truth.colors.reserve(reserve);
    const int W = cam.width, H = cam.height;
    for (int v = 0; v < H; ++v)
        for (int u = 0; u < W; ++u) {
            const size_t i = static_cast<size_t>(v) * W + u;
            const PixelHit& p = px[i];
            if (!p.valid) continue;
            double z = p.t;
            Rgb8 colour = p.colour;
            bool flying = false;
            if (m.noise) {
                // The neighbour across the largest depth jump, if it is an edge.
                const PixelHit* across = nullptr;
                double jump = m.flying_edge_m;
                const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
                for (int k = 0; k < 4; ++k) {
                    const int uu = u + du[k], vv = v + dv[k];
                    if (uu < 0 || vv < 0 || uu >= W || vv >= H) continue;
                    const PixelHit& q = px[static_cast<size_t>(vv) * W + uu];
                    if (q.valid && std::abs(q.t - p.t) > jump) {
                        jump = std::abs(q.t - p.t);
                        across = &q;
                    }
                }
                if (across && uniform01(flying_rng) < m.flying_prob) {
                    const double w = uniform01(flying_rng);
                    z = p.t + w * (across->t - p.t);
                    colour = blend(p.colour, across->colour, w);
                    flying = true;
                }
                z += m.sigma_z_coeff * z * z * normal01(noise_rng);
                if (m.disparity_step_px > 0) {
                    const double d = fb / z;
                    const double dq = std::round(d / m.disparity_step_px) * m.disparity_step_px;
                    if (!(dq > 0)) continue;
                    z = fb / dq;
                }
                if (!(z > 0)) continue;
                if (m.depth_resolution_m > 0) {
                    z = std::round(z / m.depth_resolution_m) * m.depth_resolution_m;
                    if (!(z > 0)) continue;
                }
            }
            scan.flying += flying;
            push_point(scan.cloud, dirs[i] * static_cast<float>(z), Vec3f::Zero(), colour, false);
            push_point(scan.truth, dirs[i] * static_cast<float>(p.t), p.normal_cam, p.colour, true);
        }
    return scan;
}

Scan scan_structured_light(const Scene& scene, const RayCaster& caster,
                           const StructuredLightModel& m, const Pose& T_world_cam, uint64_t seed,
                           int threads) {
    const PinholeCamera& cam = m.camera;
    std::vector<Vec3f> dirs;
    const auto hits = cast_pinhole(caster, cam, T_world_cam, threads, &dirs);
    auto px = resolve_hits(scene, hits, dirs, T_world_cam);
    const double cos_max = std::cos(m.max_incidence_deg * kDeg);
    std::mt19937_64 hole_rng(derive_seed(seed, "holes"));
    std::vector<Eigen::Vector2d> holes;
    for (int k = 0; k < m.holes; ++k)
        holes.emplace_back(uniform01(hole_rng) * cam.width, uniform01(hole_rng) * cam.height);
    const double r2 = m.hole_radius_px * m.hole_radius_px;
    std::mt19937_64 noise_rng(derive_seed(seed, "noise"));
    Scan scan;
    for (int v = 0; v < cam.height; ++v)
        for (int u = 0; u < cam.width; ++u) {
            const size_t i = static_cast<size_t>(v) * cam.width + u;
            const PixelHit& p = px[i];
            if (!p.valid || p.cos_incidence < cos_max) continue;
            bool in_hole = false;
            for (const auto& c : holes)
                in_hole = in_hole || (Eigen::Vector2d(u, v) - c).squaredNorm() < r2;
            if (in_hole) continue;
            const Vec3f exact = dirs[i] * static_cast<float>(p.t);
            const Vec3f noisy =
                exact + dirs[i].normalized() * static_cast<float>(m.sigma_m * normal01(noise_rng));
            push_point(scan.cloud, noisy, Vec3f::Zero(), p.colour, false);
            push_point(scan.truth, exact, p.normal_cam, p.colour, true);
        }
    const auto n_out = static_cast<size_t>(std::llround(m.outlier_fraction * scan.cloud.size()));
    if (n_out > 0) {
        Vec3f lo = scan.cloud.points[0], hi = lo;
        for (const auto& p : scan.cloud.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
        std::mt19937_64 out_rng(derive_seed(seed, "outliers"));
        for (size_t k = 0; k < n_out; ++k) {
            Vec3f p;
            for (int a = 0; a < 3; ++a)
                p[a] = lo[a] + static_cast<float>(uniform01(out_rng)) * (hi[a] - lo[a]);
            push_point(scan.cloud, p, Vec3f::Zero(), Rgb8{128, 128, 128}, false);
        }
    }
    scan.outliers = n_out;
    return scan;
}

DatasetItem scan_item(const std::string& who, const std::string& id, Scan scan,
                      const Pose& T_world_sensor, const Mesh& scene_mesh, const Params& p) {
    if (scan.cloud.empty()) throw Error(who + ": " + id + " returned no points");
    DatasetItem out;
    out.id = id;
    out.input = std::move(scan.cloud);
    if (p.boolean("input_normals")) out.input.normals = scan.truth.normals;
    out.gt = std::move(scan.truth);
    out.pose = T_world_sensor;
    if (p.boolean("with_mesh")) {
        auto mesh = std::make_shared<Mesh>(scene_mesh);
        const Pose to_sensor = T_world_sensor.inverse();
        for (auto& v : mesh->vertices) v = (to_sensor * v.cast<double>()).cast<float>();
        out.mesh = mesh;
    }
    return out;
}

int sensor_threads() { return static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }

Pose look_at(const Vec3d& eye, const Vec3d& target) {
    const Vec3d f = (target - eye).normalized();
    Vec3d r = f.cross(Vec3d::UnitZ());
    if (r.norm() < 1e-9) r = f.cross(Vec3d::UnitY());
    r.normalize();
    const Vec3d d = f.cross(r);
    Pose T = Pose::Identity();
    T.linear().col(0) = r;
    T.linear().col(1) = d;
    T.linear().col(2) = f;
    T.translation() = eye;
    return T;
}

}  // namespace pcb
