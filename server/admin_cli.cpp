#include "admin_cli.hpp"

#include <iomanip>
#include <ostream>
#include <sstream>

#include "auth.hpp"
#include "daemon_config.hpp"
#include "job_json.hpp"
#include "job_store.hpp"

namespace magalign {

namespace {

struct Command {
  std::vector<std::string> words;          // "user", "add", NAME / "backup", DEST
  std::optional<bool> admin;
  UserQuota quota;
  std::vector<std::string> quota_cleared;  // flags given "default"
  std::vector<std::string> store_args;     // --db, --config: read as the daemon reads them
};

Command parse_command(const std::vector<std::string>& args) {
  Command c;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&] {
      if (i + 1 >= args.size()) throw ConfigError(a + " needs a value; see magalignd --help");
      return args[++i];
    };
    if (a == "--admin" || a == "--no-admin") {
      c.admin = a == "--admin";
    } else if (a == "--db" || a == "--config") {
      c.store_args.push_back(a);
      c.store_args.push_back(value());
    } else if (a == "--max-jobs" || a == "--max-particles" || a == "--max-simulated-us") {
      const std::string v = value();
      if (v == "default") c.quota_cleared.push_back(a);
      else if (a == "--max-jobs") c.quota.max_jobs = parse_long(a, v, 1, 10000000);
      else if (a == "--max-particles") c.quota.max_particles = parse_long(a, v, 1, 2000000);
      else c.quota.max_simulated_us = parse_positive(a, v);
    } else if (a.rfind("-", 0) == 0) {
      throw ConfigError("unknown option " + a + "; see magalignd --help");
    } else {
      c.words.push_back(a);
    }
  }
  return c;
}

std::string quota_text(const std::optional<double>& v) {
  if (!v) return "default";
  std::ostringstream s;
  s << *v;
  return s.str();
}

void print_users(JobStore& store, std::ostream& out) {
  out << std::left << std::setw(20) << "name" << std::setw(7) << "role" << std::setw(10) << "max_jobs"
      << std::setw(15) << "max_particles" << std::setw(18) << "max_simulated_us" << "state\n";
  for (const UserRecord& u : store.users()) {
    auto as_double = [](const std::optional<long>& v) { return v ? std::optional<double>(*v) : std::nullopt; };
    out << std::setw(20) << u.name << std::setw(7) << (u.admin ? "admin" : "user") << std::setw(10)
        << quota_text(as_double(u.quota.max_jobs)) << std::setw(15) << quota_text(as_double(u.quota.max_particles))
        << std::setw(18) << quota_text(u.quota.max_simulated_us)
        << (u.revoked_ms ? "revoked " + iso8601_utc(*u.revoked_ms) : "active since " + iso8601_utc(u.created_ms))
        << "\n";
  }
}

int user_command(JobStore& store, const Command& c, std::ostream& out, std::ostream& err) {
  const std::string& verb = c.words.size() > 1 ? c.words[1] : std::string();
  if (verb == "list") {
    if (c.words.size() != 2) throw ConfigError("usage: magalignd user list");
    print_users(store, out);
    return 0;
  }
  if (c.words.size() != 3) throw ConfigError("usage: magalignd user add|set|token|revoke NAME; see magalignd --help");
  const std::string& name = c.words[2];
  if (!is_valid_user_name(name))
    throw ConfigError("user names are 1 to 32 of a-z, 0-9, '.', '_', '-', starting with a letter or digit; got \"" +
                      name + "\"");
  if (verb == "add") {
    if (!c.quota_cleared.empty()) throw ConfigError("user add: \"default\" is already what a new user has");
    UserRecord u;
    u.name = name;
    u.admin = c.admin.value_or(false);
    u.quota = c.quota;
    const NewToken token = make_token();
    store.add_user(u, token.stored);
    out << token.text << "\n";
    err << "user " << name << " added" << (u.admin ? " (admin)" : "")
        << "; the token above is shown only now: send it as Authorization: Bearer TOKEN\n";
    return 0;
  }
  auto existing = store.user(name);
  if (!existing) {
    err << "magalignd: there is no user \"" << name << "\" (magalignd user list shows them)\n";
    return 1;
  }
  if (verb == "set") {
    UserRecord u = *existing;
    if (c.admin) u.admin = *c.admin;
    if (c.quota.max_jobs) u.quota.max_jobs = c.quota.max_jobs;
    if (c.quota.max_particles) u.quota.max_particles = c.quota.max_particles;
    if (c.quota.max_simulated_us) u.quota.max_simulated_us = c.quota.max_simulated_us;
    for (const std::string& f : c.quota_cleared) {
      if (f == "--max-jobs") u.quota.max_jobs.reset();
      if (f == "--max-particles") u.quota.max_particles.reset();
      if (f == "--max-simulated-us") u.quota.max_simulated_us.reset();
    }
    store.update_user(u);
    print_users(store, out);
    return 0;
  }
  if (c.admin || c.quota.max_jobs || c.quota.max_particles || c.quota.max_simulated_us || !c.quota_cleared.empty())
    throw ConfigError("user " + verb + " takes no role or quota options (those are for user add and user set)");
  if (verb == "token") {
    const NewToken token = make_token();
    store.set_token(name, token.stored);
    out << token.text << "\n";
    err << "a new token for " << name << ", shown only now; the old one no longer works\n";
    return 0;
  }
  if (verb == "revoke") {
    store.revoke_user(name);
    err << "the token of " << name << " no longer works; its jobs stay (a new token: magalignd user token " << name
        << ")\n";
    return 0;
  }
  throw ConfigError("unknown user command \"" + verb + "\"; expected add, set, token, revoke or list");
}

}  // namespace

bool is_admin_command(const std::vector<std::string>& args) {
  return !args.empty() && (args[0] == "user" || args[0] == "backup");
}

int run_admin_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  Command c;
  DaemonConfig cfg;
  try {
    c = parse_command(args);
    cfg = parse_daemon_args(c.store_args);
    if (c.words[0] == "backup" && c.words.size() != 2) throw ConfigError("usage: magalignd backup DEST [--db PATH]");
  } catch (const ConfigError& e) {
    err << "magalignd: error: " << e.what() << "\n";
    return 2;
  }
  try {
    JobStore store(cfg.db, JobStore::Open::shared);
    if (c.words[0] == "backup") {
      store.backup_to(c.words[1]);
      err << "backed up " << cfg.db.string() << " to " << c.words[1] << "\n";
      return 0;
    }
    return user_command(store, c, out, err);
  } catch (const ConfigError& e) {
    err << "magalignd: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    err << "magalignd: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace magalign
