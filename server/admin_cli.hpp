// magalignd's subcommands beside the daemon itself: `user add|set|token|revoke|list` and
// `backup DEST` (kDaemonUsage). They open the --db as a shared store, so they work while a
// daemon runs on it: the daemon reads users from the database on every request.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace magalign {

// Whether args (argv without the program name) name a subcommand.
bool is_admin_command(const std::vector<std::string>& args);

// Runs it; out gets what a script reads (a token, the list), err the rest. Exit code: 0
// done, 1 the database or the user is the problem, 2 bad arguments.
int run_admin_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace magalign
