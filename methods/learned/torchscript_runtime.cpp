// The runtime, LibTorch-free: LibTorch itself is behind libpcb_torch.so (torch_module.hpp),
// opened on the first model load.
#include "methods/learned/torchscript_runtime.hpp"

#include <dlfcn.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/hash.hpp"
#include "core/model_path.hpp"
#include "methods/learned/torch_module.hpp"

namespace pcb::learned {

namespace fs = std::filesystem;

struct Model::Impl {
    void* module = nullptr;  // torch_module's handle
    ModelMeta meta;
    std::string path, sha256;
};

namespace {

// libpcb_torch.so: $PCB_TORCH_MODULE when set, else beside the executable (build/pcbench), one
// folder up (build/tests/pcb_tests), in ../lib/pcbench (an installed binary), else where this
// build put it.
const torch_module::Api& torch_api() {
    static const torch_module::Api* api = [] {
        std::vector<std::string> tried;
        if (const char* env = std::getenv("PCB_TORCH_MODULE"); env && *env) {
            tried.push_back(env);
        } else {
            std::error_code ec;
            const fs::path exe = fs::read_symlink("/proc/self/exe", ec).parent_path();
            for (const fs::path& p : {exe / "libpcb_torch.so", exe / ".." / "libpcb_torch.so",
                                      exe / ".." / "lib" / "pcbench" / "libpcb_torch.so"})
                tried.push_back(p.lexically_normal().string());
            tried.push_back(PCB_TORCH_MODULE_PATH);
        }
        std::string errors;
        for (const auto& path : tried) {
            std::error_code ec;
            if (!fs::exists(path, ec)) continue;
            void* lib = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
            if (!lib) {
                errors += std::string("; ") + dlerror();
                continue;
            }
            using Entry = const torch_module::Api* (*)();
            const auto entry = reinterpret_cast<Entry>(dlsym(lib, torch_module::kEntry));
            if (entry && entry()->version == torch_module::kVersion) return entry();
            errors += "; " + path + ": no " + torch_module::kEntry + " of version " +
                      std::to_string(torch_module::kVersion);
        }
        std::string list;
        for (const auto& t : tried) list += (list.empty() ? "" : ", ") + t;
        throw Error("the TorchScript runtime libpcb_torch.so could not be loaded (looked for " +
                    list + errors +
                    "): build it (ninja pcb_torch), or set PCB_TORCH_MODULE to its path");
    }();
    return *api;
}

torch_module::Tensor input_tensor(const std::vector<float>& values, int64_t rows, int64_t cols,
                                  const std::string& file, const char* name) {
    if (static_cast<int64_t>(values.size()) != rows * cols)
        throw Error(file + ": input '" + name + "' has " + std::to_string(values.size()) +
                    " values, expected " + std::to_string(rows * cols));
    return {true, "Float", {1, rows, cols}, values};
}

std::string shape_text(const std::vector<int64_t>& shape) {
    std::string s = "[";
    for (size_t d = 0; d < shape.size(); ++d) s += (d ? "," : "") + std::to_string(shape[d]);
    return s + "]";
}

// Checks one output (a tensor, float32, of `shape`, finite) and returns its values, row-major.
std::vector<float> output_values(const torch_module::Tensor& t, const std::vector<int64_t>& shape,
                                 const std::string& file, const std::string& name) {
    if (!t.is_tensor)
        throw Error(file + ": output '" + name + "' is a " + t.dtype + ", not a tensor");
    if (t.shape != shape)
        throw Error(file + ": output '" + name + "' has shape " + shape_text(t.shape) +
                    ", expected " + shape_text(shape));
    if (t.dtype != "Float")
        throw Error(file + ": output '" + name + "' has dtype " + t.dtype +
                    ", expected Float (float32)");
    size_t bad = 0;
    for (const float x : t.values) bad += std::isfinite(x) ? 0 : 1;
    if (bad)
        throw Error(file + ": output '" + name + "' has " + std::to_string(bad) +
                    " non-finite values");
    return t.values;
}

torch_module::Result call_forward(const Model::Impl& m,
                                  const std::vector<torch_module::Tensor>& in) {
    torch_module::Result r;
    std::string error;
    if (!torch_api().forward(m.module, in, r, error))
        throw Error(m.path + ": forward failed: " + error);
    return r;
}

std::string file_sha256(const std::string& path) {
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    const auto mtime = fs::last_write_time(path, ec).time_since_epoch().count();
    static std::mutex m;
    static std::map<std::string, std::string> known;  // "path|size|mtime" -> hash
    const std::string key = path + "|" + std::to_string(size) + "|" + std::to_string(mtime);
    {
        const std::lock_guard<std::mutex> lock(m);
        if (auto it = known.find(key); it != known.end()) return it->second;
    }
    const std::string h = sha256_hex(read_file(path));
    const std::lock_guard<std::mutex> lock(m);
    return known[key] = h;
}

std::shared_ptr<Model::Impl> load_impl(const std::string& path, const std::string& sha,
                                       ModelKind expected) {
    auto impl = std::make_shared<Model::Impl>();
    impl->path = path, impl->sha256 = sha;
    std::string meta, error;
    size_t arity = 0;
    impl->module = torch_api().load(path, meta, arity, error);
    if (!impl->module) throw Error(path + ": not a loadable TorchScript archive (" + error + ")");
    if (meta.empty())
        throw Error(path +
                    ": no pcbench.json in the archive (save it with torch.jit.save(m, path, "
                    "_extra_files={\"pcbench.json\": json.dumps(meta)}), docs/learned.md)");
    impl->meta = parse_meta(meta, path, expected);
    const size_t want = expected == ModelKind::upsampler ? 1 : 3;
    if (arity != want)
        throw Error(path + ": forward takes " + std::to_string(arity) + " arguments, expected " +
                    std::to_string(want) + " (pcbench-learned/1)");
    return impl;
}

std::mutex& cache_mutex() {
    static std::mutex m;
    return m;
}
std::map<std::string, std::shared_ptr<const Model>>& cache() {  // "path|sha256|kind" -> model
    static std::map<std::string, std::shared_ptr<const Model>> c;
    return c;
}

}  // namespace

Model::Model(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
const ModelMeta& Model::meta() const { return impl_->meta; }
const std::string& Model::path() const { return impl_->path; }
const std::string& Model::sha256() const { return impl_->sha256; }

DetectorOutput Model::detect(const std::vector<float>& xyz, const std::vector<float>& feat,
                             const std::vector<float>& nodes) const {
    const std::string& file = impl_->path;
    const auto n = static_cast<int64_t>(xyz.size() / 3), m = static_cast<int64_t>(nodes.size() / 3);
    const auto f = static_cast<int64_t>(impl_->meta.features.size());
    const torch_module::Result out = call_forward(
        *impl_, {input_tensor(xyz, n, 3, file, "xyz"), input_tensor(feat, n, f, file, "feat"),
                 input_tensor(nodes, m, 3, file, "nodes")});
    if (!out.tuple || out.outputs.size() != 2)
        throw Error(file + ": forward returned " +
                    (out.tuple ? "a tuple of " + std::to_string(out.outputs.size())
                               : (out.outputs[0].is_tensor ? "Tensor" : out.outputs[0].dtype)) +
                    ", expected the tuple (kp[1,M,3], score[1,M])");
    return {output_values(out.outputs[0], {1, m, 3}, file, "kp"),
            output_values(out.outputs[1], {1, m}, file, "score")};
}

std::vector<float> Model::describe(const std::vector<float>& xyz, const std::vector<float>& feat,
                                   const std::vector<float>& kp) const {
    const std::string& file = impl_->path;
    const auto n = static_cast<int64_t>(xyz.size() / 3), k = static_cast<int64_t>(kp.size() / 3);
    const auto f = static_cast<int64_t>(impl_->meta.features.size());
    const int64_t dim = impl_->meta.dim;
    const torch_module::Result out = call_forward(
        *impl_, {input_tensor(xyz, n, 3, file, "xyz"), input_tensor(feat, n, f, file, "feat"),
                 input_tensor(kp, k, 3, file, "kp")});
    if (out.tuple)
        throw Error(file + ": forward returned a tuple of " + std::to_string(out.outputs.size()) +
                    ", expected the tensor desc[1,K,D]");
    std::vector<float> desc = output_values(out.outputs[0], {1, k, dim}, file, "desc");
    for (int64_t r = 0; r < k; ++r) {
        double sq = 0.0;
        for (int64_t d = 0; d < dim; ++d) sq += double(desc[r * dim + d]) * desc[r * dim + d];
        if (std::abs(std::sqrt(sq) - 1.0) > 1e-3)
            throw Error(file + ": output 'desc' row " + std::to_string(r) + " has length " +
                        std::to_string(std::sqrt(sq)) +
                        ", expected 1 (rows are L2-normalised by the model)");
    }
    return desc;
}

std::vector<float> Model::upsample(const std::vector<float>& patches, int64_t batch,
                                   int64_t points) const {
    const std::string& file = impl_->path;
    if (static_cast<int64_t>(patches.size()) != batch * points * 3)
        throw Error(file + ": input 'patch' has " + std::to_string(patches.size()) +
                    " values, expected " + std::to_string(batch * points * 3));
    const torch_module::Result out =
        call_forward(*impl_, {{true, "Float", {batch, points, 3}, patches}});
    if (out.tuple)
        throw Error(file + ": forward returned a tuple of " + std::to_string(out.outputs.size()) +
                    ", expected the tensor points[B,rP,3]");
    return output_values(out.outputs[0], {batch, impl_->meta.up_ratio * points, 3}, file, "points");
}

std::shared_ptr<const Model> load_model(const std::string& model, ModelKind expected,
                                        const std::string& method) {
    if (model.empty()) throw Error(method + ": set `model` (a TorchScript file, docs/learned.md)");
    std::string path;
    try {
        path = resolve_model_path(model);
    } catch (const Error& e) {
        throw Error(method + ": " + e.what());
    }
    std::error_code ec;
    if (!fs::is_regular_file(path, ec))
        throw Error(path + ": no such model file (" + method + " `model` = \"" + model + "\"" +
                    (fs::path(model).is_relative() ? ", relative to " + models_dir() : "") + ")");
    const std::string sha = file_sha256(path);
    const std::string key =
        fs::weakly_canonical(path, ec).string() + "|" + sha + "|" + to_string(expected);
    const std::lock_guard<std::mutex> lock(cache_mutex());
    if (auto it = cache().find(key); it != cache().end()) return it->second;
    auto loaded = std::make_shared<const Model>(load_impl(path, sha, expected));
    cache().emplace(key, loaded);
    return loaded;
}

size_t loaded_model_count() {
    const std::lock_guard<std::mutex> lock(cache_mutex());
    return cache().size();
}

}  // namespace pcb::learned
