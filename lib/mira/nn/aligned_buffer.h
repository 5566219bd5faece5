// A fixed-size array of trivially copyable values starting on a 64-byte boundary (one cache
// line, one AVX-512 register), so vector loops over it never split into an address-dependent
// scalar prologue: their rounding is then a function of sizes alone, the same in every run.
#pragma once

#include <algorithm>
#include <cstddef>
#include <memory>
#include <new>
#include <span>
#include <type_traits>

namespace mira::nn {

template <typename T>
class AlignedBuffer {
  static_assert(std::is_trivially_copyable_v<T>, "AlignedBuffer holds plain values only");

 public:
  static constexpr std::size_t kAlignment = 64;

  AlignedBuffer() = default;
  // `size` values, all `value`.
  explicit AlignedBuffer(std::size_t size, T value = T()) { Assign(size, value); }
  AlignedBuffer(const AlignedBuffer& other) { *this = other; }
  AlignedBuffer& operator=(const AlignedBuffer& other) {
    if (this != &other) {
      Allocate(other.size_);
      std::copy_n(other.data(), size_, data());
    }
    return *this;
  }
  AlignedBuffer(AlignedBuffer&&) noexcept = default;
  AlignedBuffer& operator=(AlignedBuffer&&) noexcept = default;

  // Replaces the contents with `size` copies of `value` (reallocating only on a size change).
  void Assign(std::size_t size, T value) {
    if (size != size_) Allocate(size);
    std::fill_n(data(), size_, value);
  }

  T* data() { return data_.get(); }
  const T* data() const { return data_.get(); }
  std::size_t size() const { return size_; }
  T& operator[](std::size_t i) { return data_.get()[i]; }
  const T& operator[](std::size_t i) const { return data_.get()[i]; }
  std::span<T> span() { return {data(), size_}; }
  std::span<const T> span() const { return {data(), size_}; }

 private:
  struct Free {
    void operator()(T* p) const { ::operator delete(p, std::align_val_t(kAlignment)); }
  };

  void Allocate(std::size_t size) {
    data_.reset(size == 0 ? nullptr
                          : static_cast<T*>(
                                ::operator new(size * sizeof(T), std::align_val_t(kAlignment))));
    size_ = size;
  }

  std::unique_ptr<T, Free> data_;
  std::size_t size_ = 0;
};

}  // namespace mira::nn
