#pragma once
// A FIFO queue whose slots keep their memory. A std::deque allocates a node and frees one as
// elements come and go; here push() hands out a slot that still holds what an earlier element
// left in it (its vectors and strings with their capacity), for the caller to overwrite in
// place, and pop() leaves the front slot's contents for a later push. The ring grows only when
// every slot is in use, so a stream that never holds more elements than it held before
// allocates nothing (the Monitor's reports and frames in flight, FallbackScorer's frames).

#include <algorithm>
#include <cstddef>
#include <vector>

namespace lidarq {

template <class T>
class SlotRing {
 public:
  /// True when no element is queued.
  bool empty() const { return count_ == 0; }
  /// The elements queued.
  std::size_t size() const { return count_; }
  /// The slots there are (queued or free): what the ring holds without allocating.
  std::size_t slots() const { return slots_.size(); }

  /// The oldest element; the ring must not be empty.
  T& front() { return slots_[head_]; }
  const T& front() const { return slots_[head_]; }
  /// The newest element; the ring must not be empty.
  T& back() { return (*this)[count_ - 1]; }
  /// The i-th element from the front (0 the oldest).
  T& operator[](std::size_t i) { return slots_[(head_ + i) % slots_.size()]; }
  const T& operator[](std::size_t i) const { return slots_[(head_ + i) % slots_.size()]; }

  /// Appends an element and returns it: the slot as an earlier element left it (a
  /// default-constructed T in a new slot), for the caller to overwrite, reusing its memory.
  T& push() {
    if (count_ == slots_.size()) {
      // Full: make the queue contiguous from slot 0, then add a slot at its end.
      std::rotate(slots_.begin(), slots_.begin() + static_cast<std::ptrdiff_t>(head_),
                  slots_.end());
      head_ = 0;
      slots_.emplace_back();
    }
    ++count_;
    return back();
  }
  /// Removes the oldest element; its slot keeps the contents for a later push to reuse.
  void pop() {
    head_ = (head_ + 1) % slots_.size();
    --count_;
  }

 private:
  std::vector<T> slots_;
  std::size_t head_ = 0, count_ = 0;
};

}  // namespace lidarq
