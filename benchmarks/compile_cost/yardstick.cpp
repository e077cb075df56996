// The yardstick of benchmarks/compile_cost.sh: plain Eigen, the same products and training loop as
// nn_user.cpp (the forward, weight-gradient and input-gradient products of a small SimBa critic,
// float), no simba. What a user would write by hand; the cost of a simba include is stated as a
// multiple of this file's compile time.
#include <Eigen/Core>
#include <cstdio>

int main() {
  using M = Eigen::MatrixXf;
  const int in = 4, hidden = 64, batch = 32;
  M w0 = M::Random(hidden, in), w1 = M::Random(4 * hidden, hidden),
    w2 = M::Random(hidden, 4 * hidden), wv = M::Random(1, hidden);
  M g0 = M::Zero(hidden, in), g1 = M::Zero(4 * hidden, hidden), g2 = M::Zero(hidden, 4 * hidden),
    gv = M::Zero(1, hidden);
  const M x = M::Random(in, batch), target = M::Random(1, batch);
  M h0(hidden, batch), h1(4 * hidden, batch), h2(hidden, batch), v(1, batch), d(hidden, batch),
      d1(4 * hidden, batch);
  for (int step = 0; step < 100; ++step) {
    h0.noalias() = w0 * x;
    h1.noalias() = w1 * h0;
    h1 = h1.cwiseMax(0.0f);
    h2.noalias() = w2 * h1;
    h2 += h0;
    v.noalias() = wv * h2;
    const M dv = (v - target) * (2.0f / batch);
    gv.noalias() += dv * h2.transpose();
    d.noalias() = wv.transpose() * dv;
    g2.noalias() += d * h1.transpose();
    d1.noalias() = w2.transpose() * d;
    d1 = (h1.array() > 0.0f).select(d1, 0.0f);
    g1.noalias() += d1 * h0.transpose();
    d.noalias() += w1.transpose() * d1;
    g0.noalias() += d * x.transpose();
    const float lr = 1e-3f;
    w0 -= lr * g0;
    w1 -= lr * g1;
    w2 -= lr * g2;
    wv -= lr * gv;
  }
  std::printf("%g\n", static_cast<double>(v.squaredNorm()));
  return 0;
}
