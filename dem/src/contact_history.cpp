#include "demcal/dem/contact_history.hpp"
#include "heap_bytes.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace demcal::dem {

namespace {
constexpr std::uint32_t kNoSlot = std::numeric_limits<std::uint32_t>::max();

std::size_t rows(std::span<const std::uint32_t> offsets) {
  return offsets.empty() ? 0 : offsets.size() - 1;
}

}  // namespace

ContactHistory::ContactHistory(std::size_t width, std::vector<double> swap_signs)
    : width_(width), signs_(std::move(swap_signs)) {
  if (signs_.empty()) {
    signs_.assign(width_, 1.0);
  }
  if (signs_.size() != width_) {
    throw std::invalid_argument("ContactHistory: one swap sign per history slot expected");
  }
}

void ContactHistory::reset(std::span<const std::uint32_t> offsets,
                           std::span<const std::uint32_t> neighbors) {
  offsets_.assign(offsets.begin(), offsets.end());
  neighbors_.assign(neighbors.begin(), neighbors.end());
  values_.assign(neighbors.size() * width_, 0.0);
}

void ContactHistory::clear(std::size_t k) {
  std::fill_n(pair(k), width_, 0.0);
}

void ContactHistory::rebuild(std::span<const std::uint32_t> offsets,
                             std::span<const std::uint32_t> neighbors) {
  if (particle_count() != 0 && rows(offsets) != particle_count()) {
    throw std::invalid_argument("ContactHistory::rebuild: the particle count changed");
  }
  transfer({}, offsets, neighbors);
}

void ContactHistory::permute_rebuild(std::span<const std::size_t> order,
                                     std::span<const std::uint32_t> offsets,
                                     std::span<const std::uint32_t> neighbors) {
  if (order.size() != rows(offsets) ||
      (particle_count() != 0 && order.size() != particle_count())) {
    throw std::invalid_argument(
        "ContactHistory::permute_rebuild: order, old and new list disagree on the particle count");
  }
  inverse_.assign(order.size(), kNoSlot);
  for (std::size_t k = 0; k < order.size(); ++k) {
    if (order[k] >= order.size() || inverse_[order[k]] != kNoSlot) {
      throw std::invalid_argument("ContactHistory::permute_rebuild: order is not a permutation");
    }
    inverse_[order[k]] = static_cast<std::uint32_t>(k);
  }
  transfer(inverse_, offsets, neighbors);
}

void ContactHistory::transfer(std::span<const std::uint32_t> inverse,
                              std::span<const std::uint32_t> offsets,
                              std::span<const std::uint32_t> neighbors) {
  const std::size_t n = rows(offsets);
  // The old pairs that hold some history, in the new indices.
  carried_.clear();
  if (width_ > 0) {
    for (std::size_t i = 0; i < particle_count(); ++i) {
      for (std::uint32_t k = offsets_[i]; k < offsets_[i + 1]; ++k) {
        const double* h = pair(k);
        if (std::all_of(h, h + width_, [](double v) { return v == 0.0; })) {
          continue;
        }
        const std::uint32_t a = inverse.empty() ? static_cast<std::uint32_t>(i) : inverse[i];
        const std::uint32_t b = inverse.empty() ? neighbors_[k] : inverse[neighbors_[k]];
        carried_.push_back(a < b ? Carried{a, b, k, false} : Carried{b, a, k, true});
      }
    }
  }
  // Counting sort by the new first index: bucket_[i] .. bucket_[i + 1] after the placement loop
  // has moved each start to the next.
  bucket_.assign(n + 1, 0);
  for (const Carried& c : carried_) {
    ++bucket_[c.i + 1];
  }
  for (std::size_t i = 0; i < n; ++i) {
    bucket_[i + 1] += bucket_[i];
  }
  sorted_.resize(carried_.size());
  for (const Carried& c : carried_) {
    sorted_[bucket_[c.i]++] = c;
  }

  old_values_.swap(values_);
  values_.assign(neighbors.size() * width_, 0.0);
  if (slot_.size() != n) {
    slot_.assign(n, kNoSlot);
  }
  std::size_t next = 0;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t k = offsets[i]; k < offsets[i + 1]; ++k) {
      slot_[neighbors[k]] = k;
    }
    for (; next < bucket_[i]; ++next) {
      const Carried& c = sorted_[next];
      const std::uint32_t k = slot_[c.j];
      if (k == kNoSlot) {
        continue;  // the pair left the list
      }
      const double* from = old_values_.data() + std::size_t{c.k} * width_;
      double* to = values_.data() + std::size_t{k} * width_;
      for (std::size_t s = 0; s < width_; ++s) {
        to[s] = c.swapped ? signs_[s] * from[s] : from[s];
      }
    }
    for (std::uint32_t k = offsets[i]; k < offsets[i + 1]; ++k) {
      slot_[neighbors[k]] = kNoSlot;
    }
  }
  offsets_.assign(offsets.begin(), offsets.end());
  neighbors_.assign(neighbors.begin(), neighbors.end());
}

SavedContactHistory ContactHistory::saved() const {
  SavedContactHistory out;
  out.width = width_;
  for (std::size_t i = 0; i < particle_count() && width_ > 0; ++i) {
    for (std::uint32_t k = offsets_[i]; k < offsets_[i + 1]; ++k) {
      const double* h = pair(k);
      if (std::all_of(h, h + width_, [](double v) { return v == 0.0; })) {
        continue;
      }
      out.i.push_back(static_cast<std::uint32_t>(i));
      out.j.push_back(neighbors_[k]);
      out.values.insert(out.values.end(), h, h + width_);
    }
  }
  return out;
}

void ContactHistory::restore(const SavedContactHistory& saved,
                             std::span<const std::uint32_t> offsets,
                             std::span<const std::uint32_t> neighbors) {
  const std::size_t n = rows(offsets), m = saved.i.size();
  auto refuse = [](const std::string& why) {
    throw std::invalid_argument("contact history: " + why);
  };
  if (saved.width != width_ && m > 0) {
    refuse("saved with " + std::to_string(saved.width) +
           " values per pair, the contact model has " + std::to_string(width_));
  }
  if (saved.j.size() != m || saved.values.size() != m * width_) {
    refuse("the pair and value arrays disagree in size");
  }
  for (std::size_t q = 0; q < m; ++q) {
    const bool ordered = q == 0 || saved.i[q - 1] < saved.i[q] ||
                         (saved.i[q - 1] == saved.i[q] && saved.j[q - 1] < saved.j[q]);
    if (!(saved.i[q] < saved.j[q] && saved.j[q] < n && ordered)) {
      refuse("pair " + std::to_string(q) + " (" + std::to_string(saved.i[q]) + ", " +
             std::to_string(saved.j[q]) + ") is not a pair i < j < " + std::to_string(n) +
             " in list order");
    }
  }
  // The saved pairs as the aligned list of a transfer to the new one.
  offsets_.assign(n + 1, 0);
  for (std::size_t q = 0; q < m; ++q) {
    ++offsets_[saved.i[q] + 1];
  }
  for (std::size_t i = 0; i < n; ++i) {
    offsets_[i + 1] += offsets_[i];
  }
  neighbors_ = saved.j;
  values_ = saved.values;
  transfer({}, offsets, neighbors);
}

std::size_t ContactHistory::bytes() const {
  return detail::heap_bytes(signs_) + detail::heap_bytes(offsets_) +
         detail::heap_bytes(neighbors_) + detail::heap_bytes(values_) +
         detail::heap_bytes(carried_) + detail::heap_bytes(sorted_) + detail::heap_bytes(bucket_) +
         detail::heap_bytes(slot_) + detail::heap_bytes(inverse_) + detail::heap_bytes(old_values_);
}

}  // namespace demcal::dem
