// Sets the OpenMP thread count of the calling thread for a scope, restoring it afterwards: for
// adapters of libraries that parallelise with OpenMP (Open3D, PCL's *OMP classes) and whose
// results would otherwise depend on the thread count. pcb_objects does not link OpenMP; the
// library loads libgomp, so the entry points are looked up at run time (a no-op without them).
#pragma once

#include <dlfcn.h>

#include <algorithm>

namespace pcb {

class OmpThreadsScope {
public:
    explicit OmpThreadsScope(int threads)
        : set_(reinterpret_cast<void (*)(int)>(dlsym(RTLD_DEFAULT, "omp_set_num_threads"))),
          get_(reinterpret_cast<int (*)()>(dlsym(RTLD_DEFAULT, "omp_get_max_threads"))) {
        if (!set_ || !get_) return;
        previous_ = get_();
        set_(std::max(threads, 1));
    }
    ~OmpThreadsScope() {
        if (set_ && get_) set_(previous_);
    }
    OmpThreadsScope(const OmpThreadsScope&) = delete;
    OmpThreadsScope& operator=(const OmpThreadsScope&) = delete;

private:
    void (*set_)(int);
    int (*get_)();
    int previous_ = 1;
};

}  // namespace pcb
