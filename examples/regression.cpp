// The smallest complete use of simba: fit a SimBa encoder plus a value head to a noisy 2-D
// function with AdamW, printing the training loss and a held-out loss as they fall.
//
//   regression [--steps N] [--seed S]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "simba/nn.hpp"

namespace {

// The function to learn: smooth in x0, oscillating in x1.
double target_function(double x0, double x1) {
  return std::sin(2.0 * x0) + 0.5 * std::cos(3.0 * x1) * x0;
}

// Inputs uniform on [-2, 2]^2 (one column per sample), targets with Gaussian noise of std `noise`.
void make_data(simba::Rng& rng, Eigen::MatrixXf& x, Eigen::MatrixXf& y, double noise) {
  simba::fill_uniform(x, rng, -2.0, 2.0);
  for (Eigen::Index j = 0; j < x.cols(); ++j)
    y(0, j) =
        static_cast<float>(target_function(x(0, j), x(1, j)) + noise * simba::standard_normal(rng));
}

long parse_positive(const char* flag, const char* text) {
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || v <= 0) {
    std::fprintf(stderr, "regression: %s expects a positive integer, got '%s'\n", flag, text);
    std::exit(2);
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  long steps = 2000, seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help") {
      std::printf("usage: regression [--steps N] [--seed S]\n");
      return 0;
    }
    if ((flag == "--steps" || flag == "--seed") && i + 1 < argc) {
      (flag == "--steps" ? steps : seed) = parse_positive(argv[i], argv[i + 1]);
      ++i;
      continue;
    }
    std::fprintf(stderr, "regression: unknown or incomplete flag '%s' (try --help)\n", argv[i]);
    return 2;
  }

  // One ParameterStore holds every parameter of the network: layers register their groups in
  // it, then allocate() creates the contiguous value and gradient vectors.
  simba::ParameterStore<float> params;
  simba::SimbaEncoder<float> encoder(params, "encoder", /*input_dim=*/2, /*hidden=*/64,
                                     /*blocks=*/2);
  simba::ValueHead<float> head(params, "head", encoder.output_dim());
  params.allocate();
  simba::Rng rng(static_cast<std::uint64_t>(seed));
  encoder.reset_parameters(rng);
  head.reset_parameters(rng);
  simba::AdamW<float> optimizer(params, {/*lr=*/1e-3, 0.9, 0.999, 1e-8, /*weight_decay=*/1e-4});

  const Eigen::Index batch = 256;
  Eigen::MatrixXf x(2, batch), y(1, batch), dy(1, batch);
  Eigen::MatrixXf x_test(2, 2048), y_test(1, 2048);
  make_data(rng, x_test, y_test, 0.0);

  std::printf("params %ld\n%8s %12s %12s\n", static_cast<long>(params.size()), "step", "train_mse",
              "test_mse");
  for (long step = 1; step <= steps; ++step) {
    make_data(rng, x, y, 0.1);
    const Eigen::MatrixXf& prediction = head.forward(encoder.forward(x));
    dy = prediction - y;
    const float train_mse = dy.squaredNorm() / batch;
    dy *= 2.0f / batch;  // d(mean squared error)/d(prediction)

    params.zero_grad();
    encoder.backward(head.backward(dy));
    optimizer.step();

    if (step == 1 || step % (steps / 10 > 0 ? steps / 10 : 1) == 0) {
      const Eigen::MatrixXf test_prediction = head.predict(encoder.predict(x_test));
      const float test_mse = (test_prediction - y_test).squaredNorm() / y_test.cols();
      std::printf("%8ld %12.5f %12.5f\n", step, train_mse, test_mse);
    }
  }
  return 0;
}
