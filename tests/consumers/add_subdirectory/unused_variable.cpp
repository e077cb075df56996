// Deliberately triggers -Wunused-variable. It compiles because the consumer does not use -Werror;
// it would fail if simba::simba leaked the project's -Werror to its users.
int consumer_function_with_a_warning() {
  int unused = 0;
  return 1;
}
