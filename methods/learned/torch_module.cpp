// libpcb_torch.so: the one translation unit that includes LibTorch (torch_module.hpp).
#include "methods/learned/torch_module.hpp"

#include <ATen/Parallel.h>
#include <dlfcn.h>
#include <torch/csrc/jit/python/update_graph_executor_opt.h>
#include <torch/csrc/jit/runtime/graph_executor.h>
#include <torch/script.h>

#include <algorithm>
#include <mutex>

#include "core/omp_scope.hpp"

namespace pcb::learned::torch_module {
namespace {

// The first line of a LibTorch message, without its C++ backtrace.
std::string message_of(const std::exception& e) {
    const auto* c10 = dynamic_cast<const c10::Error*>(&e);
    std::string s = c10 ? c10->what_without_backtrace() : e.what();
    const size_t nl = s.find('\n');
    return nl == std::string::npos ? s : s.substr(0, nl);
}

// OpenBLAS (Debian's libblas.so.3 alternative behind LibTorch's Linear/matmul) keeps its own
// pool; looked up at run time like OmpThreadsScope (absent with another BLAS: a no-op).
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

void* load(const std::string& path, std::string& meta, size_t& arity, std::string& error) {
    try {
        torch::jit::ExtraFilesMap extra{{"pcbench.json", ""}};
        auto module =
            std::make_unique<torch::jit::Module>(torch::jit::load(path, torch::kCPU, extra));
        module->eval();
        meta = extra["pcbench.json"];
        arity = module->get_method("forward").function().getSchema().arguments().size() - 1;
        return module.release();  // kept for the process's lifetime (the runtime's cache)
    } catch (const std::exception& e) {
        error = message_of(e);
        return nullptr;
    }
}

Tensor output_of(const c10::IValue& v) {
    Tensor out;
    if (!v.isTensor()) {
        out.is_tensor = false;
        out.dtype = v.tagKind();
        return out;
    }
    at::Tensor t = v.toTensor();
    out.shape = t.sizes().vec();
    out.dtype = c10::toString(t.scalar_type());
    if (t.scalar_type() != torch::kFloat32) return out;
    t = t.to(torch::kCPU).contiguous();
    out.values.assign(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
    return out;
}

// One thread for every pool: at 2 OpenBLAS threads a Linear/conv1d/matmul/topk model's outputs
// were not bitwise equal to 1 thread's (2 LibTorch intra-op threads were; another model's
// reductions might not be), so results never depend on a thread count. The inter-op pool may be
// sized once per process, before parallel work. Without the graph executor's optimisation passes
// the profiling executor never swaps in fused kernels after a few calls, so a model's first call
// and its third run the same kernels (bitwise equal results).
bool forward(void* handle, const std::vector<Tensor>& inputs, Result& result, std::string& error) {
    static std::once_flag interop;
    std::call_once(interop, [] {
        try {
            at::set_num_interop_threads(1);
        } catch (const std::exception&) {  // already started (another LibTorch user): keep it
        }
    });
    static std::mutex calls;  // LibTorch's, OpenMP's and OpenBLAS's thread counts are global
    const std::lock_guard<std::mutex> lock(calls);
    try {
        const OmpThreadsScope omp(1);
        const BlasThreadsScope blas(1);
        at::set_num_threads(1);
        const torch::jit::GraphOptimizerEnabledGuard no_passes(false);
        const c10::InferenceMode inference;
        std::vector<c10::IValue> args;
        for (const Tensor& in : inputs)  // copied: forward must not write into the caller's data
            args.emplace_back(
                torch::from_blob(const_cast<float*>(in.values.data()), in.shape, torch::kFloat32)
                    .clone());
        const c10::IValue out = static_cast<torch::jit::Module*>(handle)->forward(std::move(args));
        result = Result{};
        result.tuple = out.isTuple();
        if (result.tuple)
            for (const auto& e : out.toTupleRef().elements())
                result.outputs.push_back(output_of(e));
        else
            result.outputs.push_back(output_of(out));
        return true;
    } catch (const std::exception& e) {
        error = message_of(e);
        return false;
    }
}

const Api api{kVersion, &load, &forward};

}  // namespace
}  // namespace pcb::learned::torch_module

extern "C" __attribute__((visibility("default"))) const pcb::learned::torch_module::Api*
pcb_torch_api() {
    return &pcb::learned::torch_module::api;
}
