// What benchmarks/compile_cost.sh measures: a user's file that builds a SimBa encoder with a value
// head, trains it with AdamW and checks its output, through one include. SIMBA_COMPILE_COST_HEADER
// names the header (simba/nn.hpp or simba/simba.hpp); the compiled mode adds
// -DSIMBA_COMPILED_LIBRARY.
#include <cstdio>

#include SIMBA_COMPILE_COST_HEADER

int main() {
  simba::ParameterStore<float> params;
  simba::SimbaEncoder<float> encoder(params, "encoder", /*input_dim=*/4, /*hidden=*/64,
                                     /*blocks=*/1);
  simba::ValueHead<float> head(params, "head", encoder.output_dim());
  params.allocate();
  simba::Rng rng(1);
  encoder.reset_parameters(rng);
  head.reset_parameters(rng);
  simba::AdamW<float> optimizer(params, {1e-3});
  const Eigen::MatrixXf x = Eigen::MatrixXf::Random(4, 32), target = Eigen::MatrixXf::Random(1, 32);
  Eigen::MatrixXf dv(1, 32);
  for (int step = 0; step < 100; ++step) {
    dv = (head.forward(encoder.forward(x)) - target) * (2.0f / 32);
    params.zero_grad();
    encoder.backward(head.backward(dv));
    optimizer.step();
  }
  std::printf("%g\n", static_cast<double>(head.predict(encoder.predict(x)).squaredNorm()));
  return 0;
}
