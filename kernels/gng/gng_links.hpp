// A neuron's links (neighbour, edge id) for the fast GNG: up to six inline, in the same 64 bytes
// as the count, so a winner's neighbours cost one cache line instead of a vector header and a
// separate allocation; larger degrees (volumes, noisy data) move to the heap.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>

namespace pcb::gng_detail {

struct Link {
    uint32_t nb, edge;
};

class LinkList {
public:
    uint32_t size() const { return size_; }
    bool empty() const { return size_ == 0; }
    Link* begin() { return data(); }
    Link* end() { return data() + size_; }
    const Link* begin() const { return data(); }
    const Link* end() const { return data() + size_; }
    Link& operator[](size_t i) { return data()[i]; }
    const Link& operator[](size_t i) const { return data()[i]; }

    void push_back(Link l) {
        if (size_ == capacity()) grow();
        data()[size_++] = l;
    }
    /// Removes entry i; the last entry takes its place.
    void erase_at(size_t i) {
        data()[i] = data()[size_ - 1];
        --size_;
    }

private:
    static constexpr uint32_t kInline = 6;
    uint32_t capacity() const { return heap_ ? heap_cap_ : kInline; }
    Link* data() { return heap_ ? heap_.get() : inline_; }
    const Link* data() const { return heap_ ? heap_.get() : inline_; }
    void grow() {
        const uint32_t cap = 2 * capacity();
        std::unique_ptr<Link[]> bigger(new Link[cap]);
        std::copy(begin(), end(), bigger.get());
        heap_ = std::move(bigger);
        heap_cap_ = cap;
    }

    uint32_t size_ = 0, heap_cap_ = 0;
    Link inline_[kInline];
    std::unique_ptr<Link[]> heap_;
};

}  // namespace pcb::gng_detail
