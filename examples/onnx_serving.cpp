// A policy trained with simba, served by ONNX Runtime: trains SAC briefly on Pendulum, exports the
// deterministic policy as DIR/policy.onnx (docs/weights.md#onnx) with Pendulum's torque bounds, and
// writes a few observations with simba's actions to DIR/check.json for examples/onnx_serve.js.
//
//   build/examples/onnx_serving /tmp
//   npm install --prefix /tmp/npm --ignore-scripts onnxruntime-node@1.30.0
//   NODE_PATH=/tmp/npm/node_modules node examples/onnx_serve.js /tmp
#include <Eigen/Core>
#include <cstdio>
#include <fstream>
#include <string>

#include "simba/rl/env_registry.hpp"
#include "simba/rl/onnx_export.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/trainer.hpp"

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : ".";
  Eigen::setNbThreads(1);
  simba::SacConfig config;  // the paper's, with small networks and a short warm-up
  config.actor = {"simba", 64, 1};
  config.critic = {"simba", 128, 1};
  config.actor_lr = config.critic_lr = config.temperature_lr = 1e-3;
  config.batch_size = 128;
  config.buffer_capacity = 10'000;
  config.warmup_steps = 1'000;
  config.seed = 0;
  simba::Sac<float> agent(simba::make_env("pendulum"), config);

  simba::TrainerConfig loop;
  loop.eval_every = 1'000;
  loop.eval_episodes = 3;
  simba::TrainerCallbacks callbacks;
  callbacks.on_report = [](const simba::TrainingReport& r) {
    std::printf("step %5lld  eval return %8.1f\n", static_cast<long long>(r.env_step),
                r.eval_return_mean);
  };
  simba::Trainer<simba::AnyEnv> trainer(agent, simba::make_env("pendulum"),
                                        simba::make_env("pendulum"), loop, callbacks);
  trainer.train(3'000);

  // The model outputs the torque itself: the agent acts in [-1, 1], Pendulum scales by 2.
  simba::OnnxOptions options;
  options.action_low = {-2.0};
  options.action_high = {2.0};
  simba::save_onnx(dir + "/policy.onnx", agent, options);

  // Observations (cos theta, sin theta, angular velocity) and simba's torques for them.
  Eigen::MatrixXd obs(3, 5);
  obs << 1, 0, -1, 0.6, 0.8,  //
      0, 1, 0, -0.8, 0.6,     //
      0, 2, -1, 4, -6;
  const Eigen::MatrixXd torque = 2.0 * agent.act_batch(obs, /*deterministic=*/true);
  std::ofstream json(dir + "/check.json");
  json.precision(9);
  json << "{\"observations\": [";
  for (Eigen::Index i = 0; i < obs.cols(); ++i)
    json << (i ? ", [" : "[") << obs(0, i) << ", " << obs(1, i) << ", " << obs(2, i) << "]";
  json << "],\n \"torques\": [";
  for (Eigen::Index i = 0; i < obs.cols(); ++i) json << (i ? ", " : "") << torque(0, i);
  json << "]}\n";
  std::printf("wrote %s/policy.onnx and %s/check.json; simba's torques:", dir.c_str(), dir.c_str());
  for (Eigen::Index i = 0; i < obs.cols(); ++i) std::printf(" %.6f", torque(0, i));
  std::printf("\n");
  return json ? 0 : 1;
}
