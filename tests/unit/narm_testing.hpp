// narm_testing.hpp - what the n-arm tests share: seeded random draws.
#pragma once

#include <Eigen/Dense>

#include <random>

#include "narm.hpp"

namespace narm_testing {

// the tests' seeded generator (one per test program)
inline std::mt19937_64 &rng()
{
    static std::mt19937_64 g(20261213);
    return g;
}

// a random symmetric positive definite matrix, eigenvalues in [lo, hi]
template <int D>
tandem::narm::Mat<D> random_spd(double lo, double hi)
{
    std::uniform_real_distribution<double> u(-1, 1), s(lo, hi);
    tandem::narm::Mat<D> Q = tandem::narm::Mat<D>::NullaryExpr([&](Eigen::Index, Eigen::Index) { return u(rng()); });
    Eigen::HouseholderQR<tandem::narm::Mat<D>> qr(Q);
    tandem::narm::Mat<D> R = qr.householderQ();
    tandem::narm::Vec<D> ev = tandem::narm::Vec<D>::NullaryExpr([&](Eigen::Index) { return s(rng()); });
    return R * ev.asDiagonal() * R.transpose();
}

}  // namespace narm_testing
