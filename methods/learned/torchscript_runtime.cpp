// The one translation unit that includes LibTorch (see torchscript_runtime.hpp).
#include "methods/learned/torchscript_runtime.hpp"

#include <ATen/Parallel.h>
#include <dlfcn.h>
#include <torch/csrc/jit/python/update_graph_executor_opt.h>
#include <torch/csrc/jit/runtime/graph_executor.h>
#include <torch/script.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/hash.hpp"
#include "core/model_path.hpp"
#include "core/omp_scope.hpp"

namespace pcb::learned {

namespace fs = std::filesystem;

struct Model::Impl {
    torch::jit::Module module;
    ModelMeta meta;
    std::string path, sha256;
};

namespace {

std::mutex& call_mutex() {  // LibTorch's and OpenBLAS's thread counts are process-wide
    static std::mutex m;
    return m;
}

// The first line of a LibTorch message, without its C++ backtrace.
std::string torch_message(const std::exception& e) {
    const auto* c10 = dynamic_cast<const c10::Error*>(&e);
    std::string s = c10 ? c10->what_without_backtrace() : e.what();
    const size_t nl = s.find('\n');
    return nl == std::string::npos ? s : s.substr(0, nl);
}

// OpenBLAS (Debian's libblas.so.3 alternative for LibTorch's Linear/matmul) keeps its own pool;
// looked up at run time like OmpThreadsScope (absent with another BLAS: a no-op).
class BlasThreadsScope {
public:
    explicit BlasThreadsScope(int threads)
        : set_(reinterpret_cast<void (*)(int)>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))),
          get_(reinterpret_cast<int (*)()>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"))) {
        if (!set_ || !get_) return;
        previous_ = get_();
        set_(std::max(threads, 1));
    }
    ~BlasThreadsScope() {
        if (set_ && get_) set_(previous_);
    }
    BlasThreadsScope(const BlasThreadsScope&) = delete;
    BlasThreadsScope& operator=(const BlasThreadsScope&) = delete;

private:
    void (*set_)(int);
    int (*get_)();
    int previous_ = 1;
};

// Runs `forward` on one thread: one intra-op (LibTorch/OpenMP) and one OpenBLAS thread, both
// restored afterwards, and one inter-op thread. Measured (tests/test_learned_runtime.cpp, Debian
// LibTorch 1.13 + OpenBLAS 0.3.21): 2 LibTorch intra-op threads gave bitwise the outputs of 1 on
// a Linear/conv1d/matmul/topk/max model, but 2 OpenBLAS threads did not (its sgemm splits the
// work differently), and another model's reductions could split by thread count too; so a stage's
// `threads` is not used for the call, and results never depend on it. Also in inference mode and
// without the graph executor's optimisation passes (the profiling executor would otherwise swap
// in fused kernels after a few calls, so a model's first call and its third could differ in the
// last bit).
c10::IValue call_forward(const Model::Impl& m, std::vector<c10::IValue> inputs) {
    static std::once_flag interop;
    std::call_once(interop, [] {
        try {
            at::set_num_interop_threads(1);  // allowed once per process, before parallel work
        } catch (const std::exception&) {    // already started (another LibTorch user): keep it
        }
    });
    const std::lock_guard<std::mutex> lock(call_mutex());
    const OmpThreadsScope omp(1);
    const BlasThreadsScope blas(1);
    at::set_num_threads(1);
    const torch::jit::GraphOptimizerEnabledGuard no_passes(false);
    const c10::InferenceMode inference;
    try {
        return const_cast<torch::jit::Module&>(m.module).forward(std::move(inputs));
    } catch (const std::exception& e) {
        throw Error(m.path + ": forward failed: " + torch_message(e));
    }
}

at::Tensor input_tensor(const std::vector<float>& values, int64_t rows, int64_t cols,
                        const std::string& file, const char* name) {
    if (static_cast<int64_t>(values.size()) != rows * cols)
        throw Error(file + ": input '" + name + "' has " + std::to_string(values.size()) +
                    " values, expected " + std::to_string(rows * cols));
    // from_blob does not copy; the contract says forward never modifies its inputs, and the
    // clone keeps a model that does from writing into the caller's vector.
    return torch::from_blob(const_cast<float*>(values.data()), {1, rows, cols}, torch::kFloat32)
        .clone();
}

std::string shape_of(const at::Tensor& t) {
    std::string s = "[";
    for (int64_t d = 0; d < t.dim(); ++d) s += (d ? "," : "") + std::to_string(t.size(d));
    return s + "]";
}

// Checks one output tensor (dtype, device, shape, finite) and returns its values, row-major.
std::vector<float> output_values(const c10::IValue& v, const std::vector<int64_t>& shape,
                                 const std::string& file, const std::string& name) {
    if (!v.isTensor()) throw Error(file + ": output '" + name + "' is not a tensor");
    at::Tensor t = v.toTensor();
    std::string want = "[";
    for (size_t d = 0; d < shape.size(); ++d) want += (d ? "," : "") + std::to_string(shape[d]);
    want += "]";
    if (t.sizes().vec() != shape)
        throw Error(file + ": output '" + name + "' has shape " + shape_of(t) + ", expected " +
                    want);
    if (t.scalar_type() != torch::kFloat32)
        throw Error(file + ": output '" + name + "' has dtype " +
                    std::string(c10::toString(t.scalar_type())) + ", expected Float (float32)");
    t = t.to(torch::kCPU).contiguous();
    std::vector<float> out(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
    size_t bad = 0;
    for (const float x : out) bad += std::isfinite(x) ? 0 : 1;
    if (bad)
        throw Error(file + ": output '" + name + "' has " + std::to_string(bad) +
                    " non-finite values");
    return out;
}

// forward's argument count, without `self`.
size_t forward_arity(torch::jit::Module& module) {
    return module.get_method("forward").function().getSchema().arguments().size() - 1;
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
    torch::jit::ExtraFilesMap extra{{"pcbench.json", ""}};
    try {
        impl->module = torch::jit::load(path, torch::kCPU, extra);
    } catch (const std::exception& e) {
        throw Error(path + ": not a loadable TorchScript archive (" + torch_message(e) + ")");
    }
    if (extra["pcbench.json"].empty())
        throw Error(path +
                    ": no pcbench.json in the archive (save it with torch.jit.save(m, path, "
                    "_extra_files={\"pcbench.json\": json.dumps(meta)}), docs/learned.md)");
    impl->meta = parse_meta(extra["pcbench.json"], path, expected);
    try {
        impl->module.eval();
        const size_t want = expected == ModelKind::upsampler ? 1 : 3;
        const size_t arity = forward_arity(impl->module);
        if (arity != want)
            throw Error(path + ": forward takes " + std::to_string(arity) +
                        " arguments, expected " + std::to_string(want) + " (pcbench-learned/1)");
    } catch (const Error&) {
        throw;
    } catch (const std::exception& e) {
        throw Error(path + ": " + torch_message(e));
    }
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
    const c10::IValue out = call_forward(
        *impl_, {input_tensor(xyz, n, 3, file, "xyz"), input_tensor(feat, n, f, file, "feat"),
                 input_tensor(nodes, m, 3, file, "nodes")});
    if (!out.isTuple() || out.toTupleRef().elements().size() != 2)
        throw Error(file + ": forward returned " + (out.isTuple() ? "a tuple of " : "") +
                    (out.isTuple() ? std::to_string(out.toTupleRef().elements().size())
                                   : std::string(out.tagKind())) +
                    ", expected the tuple (kp[1,M,3], score[1,M])");
    const auto& e = out.toTupleRef().elements();
    return {output_values(e[0], {1, m, 3}, file, "kp"), output_values(e[1], {1, m}, file, "score")};
}

std::vector<float> Model::describe(const std::vector<float>& xyz, const std::vector<float>& feat,
                                   const std::vector<float>& kp) const {
    const std::string& file = impl_->path;
    const auto n = static_cast<int64_t>(xyz.size() / 3), k = static_cast<int64_t>(kp.size() / 3);
    const auto f = static_cast<int64_t>(impl_->meta.features.size());
    const int64_t dim = impl_->meta.dim;
    const c10::IValue out = call_forward(
        *impl_, {input_tensor(xyz, n, 3, file, "xyz"), input_tensor(feat, n, f, file, "feat"),
                 input_tensor(kp, k, 3, file, "kp")});
    std::vector<float> desc = output_values(out, {1, k, dim}, file, "desc");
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
