// A user-defined layer in a model: ScaledTanh (examples/scaled_tanh.hpp) meets simba's layer shape,
// so it is put into a Sequential by naming it once, next to the library's Linear layers; the
// network owns its parameters (Network), trains with AdamW, and clone() gives an independent copy.
//
//   custom_layer [--steps N]
#include <cstdio>
#include <cstdlib>
#include <string>

#include "scaled_tanh.hpp"
#include "simba/core/random.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/sequential.hpp"
#include "simba/models/network.hpp"
#include "simba/optim/adamw.hpp"

namespace {

using Model = simba::Sequential<float>;

// The model, listed once: forward, predict, backward and reset follow from this list.
Model build(simba::ParameterStore<float>& store) {
  Model m(store, "net");
  m.add<simba::Linear<float>>("fc0", 2, 32);
  m.add<example::ScaledTanh<float>>("act0", 32);
  m.add<simba::Linear<float>>("fc1", 32, 32);
  m.add<example::ScaledTanh<float>>("act1", 32);
  m.add<simba::Linear<float>>("out", 32, 1);
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  long steps = 300;
  if (argc == 3 && std::string(argv[1]) == "--steps") steps = std::strtol(argv[2], nullptr, 10);
  if (steps <= 0 || (argc != 1 && argc != 3)) {
    std::fprintf(stderr, "usage: custom_layer [--steps N]\n");
    return 2;
  }

  simba::Rng rng(7);
  simba::Network<Model> net(build, rng);
  simba::AdamW<float> optimizer(net.params(), {/*lr=*/3e-3, 0.9, 0.999, 1e-8, 0.0});
  std::printf("%ld parameters in groups:", static_cast<long>(net.params().size()));
  for (const auto& g : net.params().groups()) std::printf(" %s", g.name.c_str());
  std::printf("\n");

  // Learn y = x0 * x1 on [-1, 1]^2.
  const Eigen::Index batch = 128;
  Eigen::MatrixXf x(2, batch), y(1, batch), dy(1, batch);
  float first = 0, last = 0;
  for (long step = 1; step <= steps; ++step) {
    simba::fill_uniform(x, rng, -1.0, 1.0);
    y = x.row(0).cwiseProduct(x.row(1));
    dy = net.forward(x) - y;
    const float mse = dy.squaredNorm() / batch;
    (step == 1 ? first : last) = mse;
    dy *= 2.0f / batch;
    net.params().zero_grad();
    net.backward(dy);
    optimizer.step();
    if (step == 1 || step % (steps / 5 > 0 ? steps / 5 : 1) == 0)
      std::printf("step %5ld  mse %.5f\n", step, mse);
  }

  // An independent copy: training the original further leaves it unchanged.
  const auto frozen = net.clone();
  const Eigen::MatrixXf before = frozen.predict(x);
  net.forward(x);
  net.params().zero_grad();
  net.backward(Eigen::MatrixXf::Ones(1, batch));
  optimizer.step();
  const bool independent = frozen.predict(x) == before && net.predict(x) != before;
  std::printf("clone independent of the original: %s\n", independent ? "yes" : "NO");
  return (last < first && independent) ? 0 : 1;
}
