// The neurons of each grid cell (gng_grid.hpp): ids and positions (the only copy: a neuron's
// position is read where the search has just been) in blocks of 8 lanes, coordinates stored by axis
// (x[8], y[8], z[8], id[8]: two cache lines), so a search computes four squared distances per SIMD
// step and reads a cell without chasing each neuron's position (memory latency and per-neuron work,
// not arithmetic, bound the search). Only occupied cells own blocks, from one pool; a cell with
// more than 8 neurons chains blocks, all full but the last. Each neuron knows its cell, block and
// lane, so adding, moving, removing and renaming are O(1) for cells of one block.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "core/types.hpp"

namespace pcb::gng_detail {

class CellLists {
public:
    static constexpr uint32_t kNil = UINT32_MAX;
    static constexpr uint32_t kLanes = 8;
    struct alignas(64) Block {
        float x[kLanes], y[kLanes], z[kLanes];
        uint32_t id[kLanes];
    };

    /// Forgets everything; `cells` empty cells.
    void reset(size_t cells) {
        dir_.assign(cells, Dir{});
        blocks_.clear(), next_.clear(), free_.clear();
    }
    size_t cells() const { return dir_.size(); }
    uint32_t cell(uint32_t id) const { return where_[id].cell; }

    /// f(block, lanes in use) for each block of the cell.
    template <class F>
    void for_each_block(uint32_t cell, F&& f) const {
        const Dir d = dir_[cell];
        uint32_t left = d.count;
        for (uint32_t b = d.first; left > 0; b = next_[b], left -= std::min(left, kLanes))
            f(blocks_[b], std::min(left, kLanes));
    }

    struct Where {
        uint32_t cell, block, lane;
    };
    Where where(uint32_t id) const { return where_[id]; }
    void prefetch(uint32_t id) const { __builtin_prefetch(where_.data() + id); }
    void prefetch_cell(uint32_t cell) const { __builtin_prefetch(dir_.data() + cell); }
    /// The first block of a cell (kNil when empty) and the cell's neuron count.
    uint32_t first_block(uint32_t cell, uint32_t& count) const {
        const Dir d = dir_[cell];
        count = d.count;
        return d.first;
    }
    uint32_t next(uint32_t block) const { return next_[block]; }  // in a chain
    const Block& block(uint32_t b) const { return blocks_[b]; }
    Vec3f position(const Where& w) const {
        const Block& b = blocks_[w.block];
        return Vec3f(b.x[w.lane], b.y[w.lane], b.z[w.lane]);
    }
    Vec3f position(uint32_t id) const { return position(where_[id]); }
    void set_position(const Where& w, const Vec3f& p) {
        Block& b = blocks_[w.block];
        b.x[w.lane] = p.x(), b.y[w.lane] = p.y(), b.z[w.lane] = p.z();
    }
    void set_position(uint32_t id, const Vec3f& p) { set_position(where_[id], p); }

    void add(uint32_t id, uint32_t cell, const Vec3f& p) {
        if (where_.size() <= id) where_.resize(id + 1);
        Dir& d = dir_[cell];
        uint32_t b = tail(d);
        if (d.count % kLanes == 0) {
            const uint32_t fresh = new_block();
            (d.count == 0 ? d.first : next_[b]) = fresh;
            b = fresh;
        }
        where_[id] = {cell, b, d.count % kLanes};
        ++d.count;
        blocks_[b].id[where_[id].lane] = id;
        set_position(id, p);
    }

    /// The cell's last lane fills the hole.
    void remove(uint32_t id) {
        const Where w = where_[id];
        Dir& d = dir_[w.cell];
        const uint32_t last = tail(d), lane = (d.count - 1) % kLanes;
        Block& from = blocks_[last];
        Block& to = blocks_[w.block];
        to.x[w.lane] = from.x[lane], to.y[w.lane] = from.y[lane], to.z[w.lane] = from.z[lane];
        to.id[w.lane] = from.id[lane];
        where_[to.id[w.lane]].block = w.block, where_[to.id[w.lane]].lane = w.lane;
        if (--d.count % kLanes != 0) return;
        free_.push_back(last);
        if (d.count == 0) {
            d.first = kNil;
        } else {
            next_[tail(d)] = kNil;
        }
    }

    /// Neuron `from` takes the free id `to`.
    void rename(uint32_t from, uint32_t to) {
        where_[to] = where_[from];
        blocks_[where_[to].block].id[where_[to].lane] = to;
    }

private:
    struct Dir {
        uint32_t first = kNil, count = 0;
    };
    uint32_t tail(const Dir& d) const {  // the block holding lane count - 1 (kNil when empty)
        uint32_t b = d.first;
        for (uint32_t n = d.count; n > kLanes; n -= kLanes) b = next_[b];
        return b;
    }
    uint32_t new_block() {
        if (!free_.empty()) {
            const uint32_t b = free_.back();
            free_.pop_back();
            next_[b] = kNil;
            return b;
        }
        blocks_.emplace_back();
        next_.push_back(kNil);
        return static_cast<uint32_t>(blocks_.size() - 1);
    }

    std::vector<Dir> dir_;  // per cell
    std::vector<Block> blocks_;
    std::vector<uint32_t> next_, free_;  // per block: the chain; free blocks
    std::vector<Where> where_;           // per neuron id
};

}  // namespace pcb::gng_detail
