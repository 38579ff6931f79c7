// The allocation counter must see allocations, or every "allocates nothing" test proves nothing.
#include <gtest/gtest.h>
#include <Eigen/Core>
#include <memory>
#include <vector>
#include "test_support/alloc_counter.hpp"

TEST(AllocationCounter, SeesOperatorNew) {
  pmilc::test::AllocationScope scope;
  auto p = std::make_unique<int>(3);
  EXPECT_EQ(*p, 3);
  EXPECT_GE(scope.allocations(), 1u);
}

TEST(AllocationCounter, SeesEigenDynamicMatrices) {
  if (!pmilc::test::counts_malloc()) GTEST_SKIP() << "malloc is owned by the sanitizer runtime in this build";
  pmilc::test::AllocationScope scope;
  Eigen::VectorXd v = Eigen::VectorXd::Ones(100);
  EXPECT_EQ(v.sum(), 100.0);
  EXPECT_GE(scope.allocations(), 1u);
}
