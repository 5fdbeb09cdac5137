// triangle_frame and singular_values_2x2: analytic layouts and singular values.
#include <gtest/gtest.h>

#include <cmath>

#include "common/triangle_frame.h"

using namespace xparam;

TEST(TriangleFrame, IsAnIsometricLayout) {
  const Eigen::Matrix2d R =
      triangle_frame(Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(1, 4, 1), Eigen::Vector3d(1, 1, 5));
  EXPECT_NEAR(R.col(0).norm(), 3.0, 1e-12) << "first edge length";
  EXPECT_NEAR(R.col(1).norm(), 4.0, 1e-12) << "second edge length";
  EXPECT_NEAR(R.determinant(), 12.0, 1e-12) << "doubled area, counter-clockwise";
  EXPECT_EQ(
      triangle_frame(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(2, 2, 2)),
      Eigen::Matrix2d::Zero())
      << "a degenerate triangle has no reference";
}

TEST(TriangleFrame, IsUpperTriangularAndInvariantUnderRigidMotion) {
  const Eigen::Vector3d a(0.3, -1, 2), b(2, 0.5, 1), c(-0.5, 1, 0);
  const Eigen::Matrix2d R = triangle_frame(a, b, c);
  EXPECT_EQ(R(1, 0), 0.0) << "the first edge lies on the first axis";
  EXPECT_GT(R(1, 1), 0.0) << "counter-clockwise layout";
  const Eigen::Matrix3d Q =
      Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(4, 5, -6);
  const Eigen::Matrix2d M = triangle_frame(Q * a + t, Q * b + t, Q * c + t);
  EXPECT_LT((M - R).cwiseAbs().maxCoeff(), 1e-12) << "a rigid motion changed the layout";
}

TEST(SingularValues2x2, MatchAnalyticCases) {
  double s1 = 0, s2 = 0;
  singular_values_2x2((Eigen::Matrix2d() << 3, 0, 0, -2).finished(), &s1, &s2);
  EXPECT_NEAR(s1, 3.0, 1e-12) << "diagonal: largest |entry|";
  EXPECT_NEAR(s2, 2.0, 1e-12) << "diagonal: smallest |entry|";
  const Eigen::Matrix2d rot = Eigen::Rotation2Dd(0.7).toRotationMatrix();
  singular_values_2x2(rot * (Eigen::Matrix2d() << 5, 0, 0, 0.5).finished() * rot.transpose(), &s1,
                      &s2);
  EXPECT_NEAR(s1, 5.0, 1e-12) << "rotated stretch: sigma1";
  EXPECT_NEAR(s2, 0.5, 1e-12) << "rotated stretch: sigma2";
  const Eigen::Matrix2d A = (Eigen::Matrix2d() << 1, 2, 3, 4).finished();
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(A);
  singular_values_2x2(A, &s1, &s2);
  EXPECT_NEAR(s1, svd.singularValues()(0), 1e-12) << "general matrix: sigma1 against Eigen's SVD";
  EXPECT_NEAR(s2, svd.singularValues()(1), 1e-12) << "general matrix: sigma2 against Eigen's SVD";
}
