#pragma once

#include <Eigen/Core>
#include <vector>

#include "dloplan/common/error.hpp"

namespace dloplan {

// A square matrix of n×n blocks of size B×B in which block (i, j) is zero unless
// |i − j| <= 2: the coupling pattern of a rod whose forces reach two masses either side
// (bending couples masses i−1, i, i+1 through node i).
template <int B>
class BlockBandMatrix {
 public:
  static constexpr int kHalfBand = 2;
  static constexpr int kBand = 2 * kHalfBand + 1;
  using Block = Eigen::Matrix<double, B, B>;

  BlockBandMatrix() = default;
  explicit BlockBandMatrix(int block_rows)
      : rows_(block_rows), blocks_(static_cast<std::size_t>(block_rows) * kBand, Block::Zero()) {}

  [[nodiscard]] int blockRows() const { return rows_; }
  [[nodiscard]] static bool inBand(int i, int j) { return i - j <= kHalfBand && j - i <= kHalfBand; }

  Block& operator()(int i, int j) { return blocks_[index(i, j)]; }
  const Block& operator()(int i, int j) const { return blocks_[index(i, j)]; }

  void setZero() {
    for (Block& b : blocks_) b.setZero();
  }

  [[nodiscard]] Eigen::MatrixXd toDense() const {
    Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(B * rows_, B * rows_);
    for (int i = 0; i < rows_; ++i) {
      for (int j = std::max(0, i - kHalfBand); j <= std::min(rows_ - 1, i + kHalfBand); ++j) {
        dense.template block<B, B>(B * i, B * j) = (*this)(i, j);
      }
    }
    return dense;
  }

 private:
  [[nodiscard]] std::size_t index(int i, int j) const {
    DLOPLAN_ASSERT(i >= 0 && i < rows_ && j >= 0 && j < rows_ && inBand(i, j), "block outside the band");
    return static_cast<std::size_t>(i) * kBand + static_cast<std::size_t>(j - i + kHalfBand);
  }

  int rows_ = 0;
  std::vector<Block> blocks_;
};

}  // namespace dloplan
