// Tests of the configuration descriptions (include/simba/rl/config_description.hpp and the
// describe_config next to each configuration): the checkpoint's field list, validate()'s per-field
// bounds and the training/architecture split all follow from one description per configuration.
#include "simba/rl/config_description.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/ppo_checkpoint.hpp"
#include "simba/rl/simbav2_checkpoint.hpp"
#include "simba/rl/td3_checkpoint.hpp"

namespace simba {
namespace config_description_test {
namespace {

// Each configuration's default fields as its checkpoints held them before the descriptions
// (printed by sac_config_fields() etc. at the commit before them): keys, order and text.
const char* const kSacDefaults[] = {"actor.arch=simba",
                                    "actor.hidden=128",
                                    "actor.depth=1",
                                    "critic.arch=simba",
                                    "critic.hidden=512",
                                    "critic.depth=2",
                                    "num_critics=unset",
                                    "actor_lr=0.0001",
                                    "critic_lr=0.0001",
                                    "temperature_lr=0.0001",
                                    "actor_weight_decay=0.01",
                                    "critic_weight_decay=0.01",
                                    "adam_beta1=0.90000000000000002",
                                    "adam_beta2=0.999",
                                    "adam_eps=1e-08",
                                    "initial_temperature=0.01",
                                    "target_entropy_scale=0.5",
                                    "tau=0.0050000000000000001",
                                    "gamma=unset",
                                    "batch_size=256",
                                    "buffer_capacity=1000000",
                                    "warmup_steps=5000",
                                    "warmup_action_repeat=1",
                                    "replay_ratio=2",
                                    "seed=0"};
const char* const kTd3Defaults[] = {"actor.arch=simba",
                                    "actor.hidden=128",
                                    "actor.depth=1",
                                    "critic.arch=simba",
                                    "critic.hidden=512",
                                    "critic.depth=2",
                                    "num_critics=2",
                                    "actor_lr=0.0001",
                                    "critic_lr=0.0001",
                                    "actor_weight_decay=0.01",
                                    "critic_weight_decay=0.01",
                                    "adam_beta1=0.90000000000000002",
                                    "adam_beta2=0.999",
                                    "adam_eps=1e-08",
                                    "tau=0.0050000000000000001",
                                    "gamma=unset",
                                    "exploration_noise=0.10000000000000001",
                                    "target_noise=0.20000000000000001",
                                    "target_noise_clip=0.5",
                                    "policy_delay=2",
                                    "batch_size=256",
                                    "buffer_capacity=1000000",
                                    "warmup_steps=5000",
                                    "warmup_action_repeat=1",
                                    "replay_ratio=2",
                                    "seed=0"};
const char* const kSimbaV2Defaults[] = {"actor.hidden=128",
                                        "actor.blocks=1",
                                        "actor.expansion=4",
                                        "critic.hidden=512",
                                        "critic.blocks=2",
                                        "critic.expansion=4",
                                        "support.atoms=101",
                                        "support.min=-5",
                                        "support.max=5",
                                        "num_critics=unset",
                                        "lr_init=0.0001",
                                        "lr_end=5e-05",
                                        "lr_decay_updates=1000000",
                                        "adam_beta1=0.9",
                                        "adam_beta2=0.999",
                                        "adam_eps=1e-08",
                                        "initial_temperature=0.01",
                                        "target_entropy_scale=0.5",
                                        "tau=0.005",
                                        "gamma=unset",
                                        "reward_g_max=5",
                                        "batch_size=256",
                                        "buffer_capacity=1000000",
                                        "warmup_steps=5000",
                                        "warmup_action_repeat=1",
                                        "replay_ratio=1",
                                        "seed=0"};
const char* const kPpoDefaults[] = {"actor.arch=simba",
                                    "actor.hidden=64",
                                    "actor.depth=1",
                                    "critic.arch=simba",
                                    "critic.hidden=128",
                                    "critic.depth=1",
                                    "actor_lr=0.00029999999999999997",
                                    "critic_lr=0.00029999999999999997",
                                    "weight_decay=0",
                                    "adam_beta1=0.90000000000000002",
                                    "adam_beta2=0.999",
                                    "adam_eps=1.0000000000000001e-05",
                                    "gamma=unset",
                                    "gae_lambda=0.94999999999999996",
                                    "num_envs=4",
                                    "rollout_steps=1024",
                                    "epochs=10",
                                    "minibatch_size=64",
                                    "clip_range=0.20000000000000001",
                                    "value_clip=0",
                                    "entropy_coef=0",
                                    "normalize_advantage=true",
                                    "max_grad_norm=0.5",
                                    "init_log_std=0",
                                    "mean_bound_coef=0",
                                    "reward_scale=1",
                                    "lr_anneal_steps=0",
                                    "seed=0"};

ConfigFields fields_of(const SacConfig& c) { return sac_config_fields(c); }
ConfigFields fields_of(const Td3Config& c) { return td3_config_fields(c); }
ConfigFields fields_of(const SimbaV2SacConfig& c) { return simbav2_sac_config_fields(c); }
ConfigFields fields_of(const PpoConfig& c) { return ppo_config_fields(c); }

// Small valid configurations (a PPO rollout the minibatch divides), every optional set.
template <class Config>
Config valid_config() {
  Config c;
  c.gamma = 0.9;
  if constexpr (std::is_same_v<Config, SacConfig> || std::is_same_v<Config, SimbaV2SacConfig>)
    c.num_critics = 2;
  if constexpr (std::is_same_v<Config, PpoConfig>) {
    c.num_envs = 2;
    c.rollout_steps = 8;
    c.minibatch_size = 4;
  }
  return c;
}

template <class Config>
std::vector<FieldInfo> described(const Config& c) {
  std::vector<FieldInfo> out;
  describe_config(c, [&](const FieldInfo& f, const auto&) { out.push_back(f); });
  return out;
}

// Sets field number `index` of c (in description order) to `bad`, converted to the field's type.
template <class Config, class Value>
void set_field(Config& c, std::size_t index, const Value& bad) {
  std::size_t k = 0;
  describe_config(c, [&](const FieldInfo&, auto& field) {
    if (k++ != index) return;
    using F = std::decay_t<decltype(field)>;
    using T =
        typename std::conditional_t<detail::is_optional<F>::value, F, std::optional<F>>::value_type;
    if constexpr (std::is_same_v<T, std::string> == std::is_same_v<Value, std::string>)
      field = static_cast<T>(bad);
    else
      ADD_FAILURE() << "a text for a number or a number for a text";
  });
}

// Values outside a numeric bound (NaN and infinities only for real fields).
std::vector<double> outside(const FieldBound& b, bool real) {
  using T = FieldBound::Type;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> v;
  switch (b.type) {
    case T::kNone:
    case T::kTextEither:
      break;
    case T::kFinite:
      v = {nan, inf, -inf};
      break;
    case T::kFiniteNonneg:
      v = {-1e-3, -1, nan, inf};
      break;
    case T::kPositive:
      v = {0, -1, nan, inf};
      break;
    case T::kClosed:
      v = {b.lo - 1, b.hi + 1};
      if (real) v.insert(v.end(), {std::nextafter(b.lo, -inf), std::nextafter(b.hi, inf), nan});
      break;
    case T::kHalfOpen:
      v = {b.lo - 1, b.hi};
      if (real) v.push_back(nan);
      break;
    case T::kOpen:
      v = {b.lo, b.hi};
      if (real) v.push_back(nan);
      break;
    case T::kAtLeast:
      v = {b.lo - 1};
      break;
    case T::kEither:
      v = {std::min(b.lo, b.hi) - 1, std::max(b.lo, b.hi) + 1};
      break;
  }
  return v;
}

template <class Config>
bool real_field(const Config& c, std::size_t index) {
  bool real = false;
  std::size_t k = 0;
  describe_config(c, [&](const FieldInfo&, const auto& field) {
    using F = std::decay_t<decltype(field)>;
    if (k++ == index)
      real = std::is_floating_point_v<F> || std::is_same_v<F, std::optional<double>>;
  });
  return real;
}

// The property for every field of Config: each value outside its described bound is refused by
// validate() with "<where>[.group]: <name> must be <bound>, got ..."; the valid configuration
// passes. Returns how many values were tried.
template <class Config>
int check_bounds_are_validated(const std::string& where) {
  const Config base = valid_config<Config>();
  EXPECT_NO_THROW(validate(base));
  const std::vector<FieldInfo> fields = described(base);
  int tried = 0;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const FieldInfo& f = fields[i];
    const std::string prefix = (*f.group ? where + "." + f.group : where) + ": " + f.name +
                               " must be " + detail::bound_text(f.bound) + ", got ";
    const auto expect_refused = [&](const Config& c, const std::string& what) {
      ++tried;
      try {
        validate(c);
        ADD_FAILURE() << where << " accepted " << f.key() << " = " << what;
      } catch (const std::invalid_argument& e) {
        EXPECT_EQ(std::string(e.what()).rfind(prefix, 0), 0u)
            << f.key() << " = " << what << ": " << e.what();
      }
    };
    if (f.bound.type == FieldBound::Type::kTextEither) {
      Config c = base;
      set_field(c, i, std::string("cnn"));
      expect_refused(c, "cnn");
    }
    for (const double bad : outside(f.bound, real_field(base, i))) {
      Config c = base;
      set_field(c, i, bad);
      expect_refused(c, std::to_string(bad));
    }
  }
  return tried;
}

// The description's keys are the checkpoint list's, in its order, and a default configuration's
// list is the golden one (keys and text, so the files are byte-identical to earlier ones).
template <class Config, std::size_t N>
void check_checkpoint_list(const char* const (&golden)[N]) {
  const Config c;
  const ConfigFields fields = fields_of(c);
  const std::vector<FieldInfo> desc = described(c);
  ASSERT_EQ(fields.size(), desc.size());
  for (std::size_t i = 0; i < desc.size(); ++i) EXPECT_EQ(fields[i].first, desc[i].key());
  ASSERT_EQ(fields.size(), N);
  for (std::size_t i = 0; i < N; ++i)
    EXPECT_EQ(fields[i].first + "=" + fields[i].second, golden[i]);
  std::set<std::string> keys;
  for (const FieldInfo& f : desc) EXPECT_TRUE(keys.insert(f.key()).second) << f.key() << " twice";
}

// The documented split (staged_agent_checkpoint.hpp, docs/simba_sac.md): the networks (actor.*,
// critic.*), num_critics and SimbaV2's support.* must match on load; every other field is a
// training setting.
bool documented_architecture(const std::string& key) {
  for (const char* group : {"actor.", "critic.", "support."})
    if (key.rfind(group, 0) == 0) return true;
  return key == "num_critics";
}

template <class Config>
std::set<std::string> check_kinds() {
  std::set<std::string> training;
  for (const FieldInfo& f : described(Config{})) {
    const bool arch = f.kind == FieldKind::kArchitecture;
    EXPECT_EQ(arch, documented_architecture(f.key())) << f.key();
    EXPECT_EQ(is_training_field<Config>(f.key()), !arch) << f.key();
    EXPECT_TRUE(*f.help) << f.key() << " has no help text";
    if (!arch) training.insert(f.key());
  }
  EXPECT_FALSE(is_training_field<Config>("a_field_nobody_knows"));
  EXPECT_FALSE(is_training_field<Config>(""));
  return training;
}

TEST(ConfigDescription, EveryFieldIsInTheCheckpointListInOrderWithTheSameText) {
  check_checkpoint_list<SacConfig>(kSacDefaults);
  check_checkpoint_list<Td3Config>(kTd3Defaults);
  check_checkpoint_list<SimbaV2SacConfig>(kSimbaV2Defaults);
  check_checkpoint_list<PpoConfig>(kPpoDefaults);
}

TEST(ConfigDescription, AValueOutsideEachDescribedBoundIsRefusedNamingTheField) {
  EXPECT_GT(check_bounds_are_validated<SacConfig>("SacConfig"), 60);
  EXPECT_GT(check_bounds_are_validated<Td3Config>("Td3Config"), 60);
  EXPECT_GT(check_bounds_are_validated<SimbaV2SacConfig>("SimbaV2SacConfig"), 60);
  EXPECT_GT(check_bounds_are_validated<PpoConfig>("PpoConfig"), 60);
}

TEST(ConfigDescription, TrainingAndArchitectureFieldsAreTheDocumentedOnes) {
  std::set<std::string> training;
  for (const auto& keys : {check_kinds<SacConfig>(), check_kinds<Td3Config>(),
                           check_kinds<SimbaV2SacConfig>(), check_kinds<PpoConfig>()})
    training.insert(keys.begin(), keys.end());
  // The set that staged_agent_checkpoint.hpp kept by hand before the descriptions.
  const std::set<std::string> kept_by_hand = {"actor_lr",
                                              "critic_lr",
                                              "temperature_lr",
                                              "actor_weight_decay",
                                              "critic_weight_decay",
                                              "weight_decay",
                                              "adam_beta1",
                                              "adam_beta2",
                                              "adam_eps",
                                              "initial_temperature",
                                              "target_entropy_scale",
                                              "tau",
                                              "gamma",
                                              "batch_size",
                                              "buffer_capacity",
                                              "warmup_steps",
                                              "warmup_action_repeat",
                                              "replay_ratio",
                                              "seed",
                                              "exploration_noise",
                                              "target_noise",
                                              "target_noise_clip",
                                              "policy_delay",
                                              "lr_init",
                                              "lr_end",
                                              "lr_decay_updates",
                                              "reward_g_max",
                                              "gae_lambda",
                                              "num_envs",
                                              "rollout_steps",
                                              "epochs",
                                              "minibatch_size",
                                              "clip_range",
                                              "value_clip",
                                              "entropy_coef",
                                              "normalize_advantage",
                                              "max_grad_norm",
                                              "init_log_std",
                                              "mean_bound_coef",
                                              "reward_scale",
                                              "lr_anneal_steps"};
  EXPECT_EQ(training, kept_by_hand);
}

// SimbaV2's validate() dropped the batch and buffer bounds the other configurations have; from
// the description it has them.
TEST(ConfigDescription, SimbaV2HasTheBatchAndBufferBoundsOfTheOthers) {
  SimbaV2SacConfig c = valid_config<SimbaV2SacConfig>();
  c.batch_size = Index{1} << 31;
  try {
    validate(c);
    ADD_FAILURE() << "batch 2^31 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "SimbaV2SacConfig: batch_size must be in [1, 1048576], got 2147483648");
  }
  c = valid_config<SimbaV2SacConfig>();
  c.buffer_capacity = SacConfig::kMaxBufferCapacity + 1;
  EXPECT_THROW(validate(c), std::invalid_argument);
  c.buffer_capacity = SacConfig::kMaxBufferCapacity;
  EXPECT_NO_THROW(validate(c));
}

// The messages the other tests and the CLI rely on are unchanged.
TEST(ConfigDescription, MessagesKeepTheirWording) {
  const auto message = [](const auto& c) {
    try {
      validate(c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  SacConfig s = valid_config<SacConfig>();
  s.replay_ratio = 1e17;
  EXPECT_EQ(message(s), "SacConfig: replay_ratio must be in [0, 1024], got 1e+17");
  s = valid_config<SacConfig>();
  s.batch_size = Index{1} << 31;
  EXPECT_EQ(message(s), "SacConfig: batch_size must be in [1, 1048576], got 2147483648");
  s = valid_config<SacConfig>();
  s.critic.arch = "cnn";
  EXPECT_EQ(message(s), "SacConfig.critic: arch must be \"simba\" or \"mlp\", got \"cnn\"");
  s = valid_config<SacConfig>();
  s.actor.arch = "mlp";
  s.actor.depth = 0;
  EXPECT_EQ(message(s), "SacConfig.actor: the number of layers must be >= 1");
  PpoConfig p = valid_config<PpoConfig>();
  p.clip_range = 1.5;
  EXPECT_EQ(message(p), "PpoConfig: clip_range must be in (0, 1), got 1.5");
  p = valid_config<PpoConfig>();
  p.minibatch_size = 5;
  EXPECT_EQ(message(p), "PpoConfig: minibatch_size (5) must divide num_envs * rollout_steps (16)");
  Td3Config t = valid_config<Td3Config>();
  t.policy_delay = 0;
  EXPECT_EQ(message(t), "Td3Config: policy_delay must be >= 1, got 0");
  SimbaV2SacConfig v = valid_config<SimbaV2SacConfig>();
  v.support.min = v.support.max;
  EXPECT_EQ(message(v), "SimbaV2SacConfig.support: min must be < max, got min 5, max 5");
}

// field_info finds a field by its checkpoint key (the CLI takes its flags' ranges from it).
TEST(ConfigDescription, FieldInfoFindsAFieldByKey) {
  const std::optional<FieldInfo> f = field_info<SacConfig>("critic.depth");
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->kind, FieldKind::kArchitecture);
  EXPECT_EQ(f->bound.type, FieldBound::Type::kAtLeast);
  EXPECT_EQ(field_info<SacConfig>("replay_ratio")->bound.hi, SacConfig::kMaxReplayRatio);
  EXPECT_FALSE(field_info<Td3Config>("temperature_lr").has_value());
}

}  // namespace
}  // namespace config_description_test
}  // namespace simba
