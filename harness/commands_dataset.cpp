// pcbench dataset MANIFEST --export DIR: the manifest's dataset items as files other tools open.
//
// DIR/<n>_<dataset label>/ per dataset configuration of the manifest (n = its position):
//   <item>.ply         the input cloud (views in their own sensor frame)
//   <item>.gt.ply      ground-truth points (with normals when the generator has them)
//   <item>.mesh.ply    ground-truth mesh (in the item's frame)
//   <item>.b.ply       pairs made by the generator: view B, in its own frame
//   poses.txt          views: "<item> r00 r01 r02 t0 r10 r11 r12 t1 r20 r21 r22 t2" = T_world_view
//   pairs.txt          "<A> <B> <12 numbers of T_A_B>" (file stems; maps B's points into A's
//                      frame: A is the registration target, B the source)
//   dataset.json       generator, params, items with their data seeds
// Item ids become file names with '/' replaced by '_'. poses.txt is the named-poses format that
// the cloud_folder loader reads back.
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <set>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/io.hpp"
#include "harness/commands.hpp"
#include "harness/manifest.hpp"

namespace pcb::cli {

namespace {

namespace fs = std::filesystem;

std::string file_stem(const std::string& id) {
    std::string s = id;
    for (char& c : s)
        if (c == '/' || c == '\\' || c == ' ' || c == ':') c = '_';
    return s;
}

std::string pose_row(const Pose& T) {
    std::ostringstream os;
    os << std::setprecision(17);
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) os << (r || c ? " " : "") << T.matrix()(r, c);
    return os.str();
}

struct Folder {
    std::string dir;
    ojson info;
    std::set<std::string> written;  // item ids
    std::vector<std::pair<std::string, Pose>> poses;
    std::vector<std::string> pairs;
};

// Callers skip items already written (f.written) before building them.
void write_item(Folder& f, const DatasetItem& item, uint64_t seed) {
    f.written.insert(item.id);
    const std::string base = f.dir + "/" + file_stem(item.id);
    write_cloud(base + ".ply", item.input);
    ojson entry{{"id", item.id}, {"data_seed", seed}, {"points", item.input.size()}};
    if (!item.gt.empty()) write_cloud(base + ".gt.ply", item.gt);
    if (item.mesh) write_mesh(base + ".mesh.ply", *item.mesh);
    if (item.pose) f.poses.emplace_back(item.id, *item.pose);
    if (item.is_pair()) {
        write_cloud(base + ".b.ply", *item.input_b);
        f.pairs.push_back(file_stem(item.id) + " " + file_stem(item.id) + ".b " +
                          pose_row(*item.T_ab));
    }
    f.info["items"].push_back(entry);
    std::cout << base << ".ply: " << item.input.size() << " points"
              << (item.gt.empty() ? "" : ", " + std::to_string(item.gt.size()) + " gt points")
              << (item.is_pair() ? ", pair with " + std::to_string(item.input_b->size()) : "")
              << "\n";
}

// The manifest with `non_finite` set in every dataset entry whose generator declares it.
Plan with_non_finite(const Plan& plan, const std::string& policy) {
    ojson m = plan.manifest;
    auto set = [&](ojson& entry) {
        const DatasetInfo* info = Registry::get().dataset(entry.value("generator", ""));
        if (!info || !find_param(info->params, "non_finite")) return;
        if (!entry.contains("params")) entry["params"] = ojson::object();
        if (!entry["params"].contains("non_finite")) entry["params"]["non_finite"] = policy;
    };
    if (m.contains("dataset")) set(m["dataset"]);
    if (m.contains("datasets"))
        for (auto& e : m["datasets"]) set(e);
    return make_plan(m, plan.file);
}

}  // namespace

int export_dataset(const std::string& manifest, const std::string& dir,
                   const std::string& non_finite) {
    Plan plan = load_plan(manifest);
    if (!non_finite.empty()) plan = with_non_finite(plan, non_finite);
    std::map<std::string, Folder> folders;  // by dataset pointer + params
    std::set<std::string> pairs_done;
    for (const auto& r : plan.runs) {
        const auto& d = r.dataset;
        const std::string folder_key = d.pointer + d.params.values().dump();
        auto [it, fresh] = folders.try_emplace(folder_key);
        Folder& f = it->second;
        if (fresh) {
            f.dir =
                (fs::path(dir) / (std::to_string(folders.size() - 1) + "_" + file_stem(d.label)))
                    .string();
            fs::create_directories(f.dir);
            f.info = ojson{{"generator", d.generator},
                           {"label", d.label},
                           {"params", ojson::parse(d.params.values().dump())},
                           {"manifest_seed", plan.seed},
                           {"items", ojson::array()}};
        }
        if (!d.is_view_pair()) {
            if (!f.written.count(d.item))
                write_item(f, d.info->make(d.params, d.item, r.data_seed), r.data_seed);
            continue;
        }
        if (!f.written.count(d.view_a))
            write_item(f, d.info->make(d.params, d.view_a, r.data_seed), r.data_seed);
        if (!f.written.count(d.view_b))
            write_item(f, d.info->make(d.params, d.view_b, r.data_seed_b), r.data_seed_b);
        if (!pairs_done.insert(folder_key + d.item).second) continue;
        const Pose* pa = nullptr;
        const Pose* pb = nullptr;
        for (const auto& [id, T] : f.poses) {
            if (id == d.view_a) pa = &T;
            if (id == d.view_b) pb = &T;
        }
        if (!pa || !pb)
            throw Error("dataset '" + d.generator + "': views of the pair " + d.item +
                        " have no poses");
        f.pairs.push_back(file_stem(d.view_a) + " " + file_stem(d.view_b) + " " +
                          pose_row(pa->inverse() * *pb));
    }
    for (auto& [key, f] : folders) {
        if (!f.poses.empty()) {
            std::string text;
            for (const auto& [id, T] : f.poses) text += file_stem(id) + " " + pose_row(T) + "\n";
            atomic_write_string(f.dir + "/poses.txt", text);
        }
        if (!f.pairs.empty()) {
            std::string text;
            for (const auto& line : f.pairs) text += line + "\n";
            atomic_write_string(f.dir + "/pairs.txt", text);
        }
        atomic_write_string(f.dir + "/dataset.json", f.info.dump(2) + "\n");
        std::cout << f.dir << ": " << f.written.size() << " items"
                  << (f.pairs.empty() ? "" : ", " + std::to_string(f.pairs.size()) + " pairs")
                  << "\n";
    }
    return 0;
}

}  // namespace pcb::cli
