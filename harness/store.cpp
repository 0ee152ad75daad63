#include "harness/store.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <optional>
#include <thread>
#include <vector>

#include "core/error.hpp"
#include "core/fs.hpp"

namespace pcb {

namespace fs = std::filesystem;

std::string runs_dir(const std::string& out_dir) { return (fs::path(out_dir) / "runs").string(); }

std::string record_path(const std::string& out_dir, const std::string& run_id) {
    return (fs::path(runs_dir(out_dir)) / (run_id + ".json")).string();
}

void write_record(const std::string& out_dir, const RunRecord& record) {
    atomic_write_string(record_path(out_dir, record.run_id), to_json(record).dump(2) + "\n");
}

RunRecord read_record(const std::string& path) {
    ojson j;
    try {
        j = ojson::parse(read_file(path));
    } catch (const ojson::exception& e) {
        throw Error(path + ": invalid JSON (" + e.what() + ")");
    }
    return record_from_json(j, path);
}

std::map<std::string, RunRecord> load_records(const std::string& out_dir, bool clean_temp) {
    std::map<std::string, RunRecord> out;
    const fs::path dir = runs_dir(out_dir);
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return out;
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(dir)) {
        const std::string name = entry.path().filename().string();
        if (is_atomic_temp_name(name)) {
            // A record is written in milliseconds: a temporary file older than 10 minutes was
            // left by a killed writer. Younger ones may be another process's write in flight
            // (several processes share a folder), so they stay.
            const auto written = fs::last_write_time(entry.path(), ec);
            const double age_s =
                ec ? 0.0
                   : std::chrono::duration<double>(fs::file_time_type::clock::now() - written)
                         .count();
            if (clean_temp && age_s > 600.0) fs::remove(entry.path(), ec);
            continue;
        }
        if (entry.path().extension() == ".json") files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());  // messages in a stable order
    // Parsing dominates (10^5 records): one slice of the files per hardware thread.
    std::vector<std::optional<RunRecord>> read(files.size());
    std::vector<std::string> errors(files.size());
    const size_t workers = std::max<size_t>(
        1, std::min<size_t>(std::thread::hardware_concurrency(), files.size() / 256 + 1));
    std::vector<std::thread> pool;
    for (size_t w = 0; w < workers; ++w)
        pool.emplace_back([&, w] {
            for (size_t i = w; i < files.size(); i += workers) {
                try {
                    RunRecord r = read_record(files[i].string());
                    if (r.run_id + ".json" != files[i].filename().string())
                        throw Error(files[i].string() + ": run_id does not match the file name");
                    read[i] = std::move(r);
                } catch (const std::exception& e) {
                    errors[i] = e.what();
                }
            }
        });
    for (auto& t : pool) t.join();
    for (size_t i = 0; i < files.size(); ++i) {
        if (read[i]) {
            std::string id = read[i]->run_id;
            out.emplace(std::move(id), std::move(*read[i]));
        } else {
            std::cerr << "pcbench: ignoring unreadable record: " << errors[i] << "\n";
        }
    }
    return out;
}

std::map<std::string, RunRecord> load_records_of(const std::string& out_dir,
                                                 const std::vector<std::string>& run_ids) {
    std::map<std::string, RunRecord> out;
    std::error_code ec;
    for (const auto& id : run_ids) {
        const std::string path = record_path(out_dir, id);
        if (!fs::exists(path, ec)) continue;
        try {
            RunRecord r = read_record(path);
            if (r.run_id != id) throw Error(path + ": run_id does not match the file name");
            out.emplace(id, std::move(r));
        } catch (const std::exception& e) {
            std::cerr << "pcbench: ignoring unreadable record: " << e.what() << "\n";
        }
    }
    return out;
}

bool stored_ok(const std::string& out_dir, const std::string& run_id) {
    const std::string path = record_path(out_dir, run_id);
    std::error_code ec;
    if (!fs::exists(path, ec)) return false;
    try {
        return read_record(path).ok();
    } catch (const std::exception&) {
        return false;
    }
}

void save_manifest(const std::string& out_dir, const Plan& plan) {
    const ojson& saved = plan.manifest;
    const std::string path = (fs::path(out_dir) / "manifest.json").string();
    if (fs::exists(path)) {
        // One folder holds one experiment: mixing two would make report and compare lie.
        std::string previous;
        try {
            previous = ojson::parse(read_file(path)).value("name", "");
        } catch (const std::exception&) {
        }
        if (!previous.empty() && previous != plan.name)
            throw Error(out_dir + " holds results of experiment '" + previous + "', not '" +
                        plan.name + "'; choose another --out");
    }
    atomic_write_string(path, saved.dump(2) + "\n");
    // Where its relative paths resolved (harness/plan.hpp PlanOrigin): report and compare plan
    // the same run ids from any working directory.
    atomic_write_string((fs::path(out_dir) / "origin.json").string(),
                        ojson{{"manifest", plan.file},
                              {"manifest_dir", plan.origin.manifest_dir},
                              {"work_dir", plan.origin.work_dir}}
                                .dump(2) +
                            "\n");
}

Plan load_stored_plan(const std::string& out_dir) {
    const std::string path = (fs::path(out_dir) / "manifest.json").string();
    if (!fs::exists(path))
        throw Error(out_dir +
                    ": no manifest.json here; is this a folder written by `pcbench run`?");
    const std::string origin_path = (fs::path(out_dir) / "origin.json").string();
    if (!fs::exists(origin_path)) return load_plan(path);
    ojson o;
    try {
        o = ojson::parse(read_file(origin_path));
        return load_plan(path, PlanOrigin{o.at("manifest_dir").get<std::string>(),
                                          o.at("work_dir").get<std::string>()});
    } catch (const ojson::exception& e) {
        throw Error(origin_path + ": " + e.what() +
                    " (expected {\"manifest_dir\", \"work_dir\"}; delete it to resolve paths "
                    "from the working directory)");
    }
}

}  // namespace pcb
