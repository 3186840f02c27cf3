// Subcommands of the `proxguard` multi-tool. Each returns the process exit code
// (0 ok, 1 rejected input or failed check, 2 usage error). argv[0] is the subcommand name.
#pragma once

namespace proxguard::tool {

int cmd_config(int argc, char** argv);
int cmd_classify(int argc, char** argv);
int cmd_bench(int argc, char** argv);
int cmd_kin(int argc, char** argv);
int cmd_calibrate(int argc, char** argv);
int cmd_simulate(int argc, char** argv);

}  // namespace proxguard::tool
