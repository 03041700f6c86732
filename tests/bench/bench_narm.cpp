// bench_narm N: one control step of the 6-D, 2-arm elastic law (TaskSpaceLaw<6, 2>::step:
// fixed-size Eigen, no allocation), N times; prints ns per step.
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "narm.hpp"

using namespace tandem::narm;

int main(int argc, char **argv)
{
    const long n = argc > 1 ? std::atol(argv[1]) : 200000;
    ElasticLaw<6, 2>::Design d;
    d.kpmd = Mat<6>::Identity() * 900;
    d.kvmd = Mat<6>::Identity() * 60;
    d.kpd[0] = d.kpd[1] = Mat<6>::Identity() * 1e4;
    d.kvd[0] = d.kvd[1] = Mat<6>::Identity() * 200;
    Mat<6> M = Mat<6>::Identity();
    std::array<Mat<6>, 2> W = {Mat<6>::Identity() * 3, Mat<6>::Identity() * 4};
    std::array<Mat<6>, 2> K = {Mat<6>::Identity() * 1000, Mat<6>::Identity() * 2000};
    std::array<Mat<6>, 2> A = {Mat<6>::Identity(), Mat<6>::Identity()};
    TaskSpaceLaw<6, 2> law;
    law.configure(d, M, W, K, A);
    Vec<6> xm = Vec<6>::Constant(1e-3), vm = Vec<6>::Zero(), xmd = Vec<6>::Zero();
    std::array<Vec<6>, 2> x = {Vec<6>::Constant(2e-3), Vec<6>::Constant(-1e-3)}, v = {Vec<6>::Zero(), Vec<6>::Zero()}, u;
    double acc = 0;
    auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < n; ++k) {
        xm(0) = 1e-3 + 1e-9 * (double)(k % 7);
        law.step(xmd, xm, vm, x, v, u);
        acc += u[0](0);
    }
    auto t1 = std::chrono::steady_clock::now();
    std::printf("narm 6-D 2-arm %ld steps %.1f ns/step (checksum %.3g)\n", n,
                std::chrono::duration<double, std::nano>(t1 - t0).count() / (double)n, acc);
    return 0;
}
