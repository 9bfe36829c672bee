#include "http_api.hpp"

#include <httplib.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>

#include <nlohmann/json.hpp>

#include "frame_export.hpp"
#include "frame_file.hpp"
#include "json_path.hpp"
#include "lammps_deck.hpp"
#include "parse_number.hpp"
#include "pole_figure.hpp"
#include "job_json.hpp"
#include "presets.hpp"
#include "request_origin.hpp"
#include "renderer.hpp"
#include "result_files.hpp"
#include "series_columns.hpp"
#include "spec_json.hpp"
#include "sweep.hpp"

namespace magalign {

using nlohmann::json;
using httplib::Request;
using httplib::Response;
using Clock = std::chrono::steady_clock;

namespace {

// An answer with a status >= 400 and RequestError's body. Only this file maps errors to
// HTTP statuses: a RequestError from the service layer is a 400.
struct ApiError : RequestError {
  ApiError(int status, const std::string& message, json details = json::array())
      : RequestError(message, std::move(details)), status(status) {}
  ApiError& with_limit(const std::string& name, json value) {
    RequestError::with_limit(name, std::move(value));
    return *this;
  }
  int status;
};

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : sep) + s;
  return out;
}

// Invalid UTF-8 can only come from a client (echoed in a parse error); it is replaced,
// never a reason to fail the answer.
void send_json(Response& res, int status, const json& body, int indent = -1) {
  res.status = status;
  res.set_content(body.dump(indent, ' ', false, json::error_handler_t::replace) + "\n", "application/json");
}

// No spec nests deeper than 4 levels; far deeper bodies would only cost stack.
constexpr int kMaxJsonDepth = 32;
// GET /jobs/{id}/series: rows of one JSON answer by default and at most (a row is about
// 350 bytes of JSON).
constexpr long kSeriesPage = 10000, kMaxSeriesPage = 100000;

// json::parse with a nesting limit: too deep answers 400 naming the top-level key under
// which it happened, before the deep value is ever built.
// A number too large for a double (1e999) answers 400 at its path: the parser's events
// keep the place of the value being read (the key in each object, the index in each array).
json parse_body(const std::string& text) {
  struct Level {
    bool array;
    std::string key;  // objects: the key being read
    long index = 0;   // arrays: the element being read
  };
  std::vector<Level> at;
  auto path = [&]() {
    std::string p;
    for (const Level& l : at) p += "/" + (l.array ? std::to_string(l.index) : pointer_token(l.key));
    return p;
  };
  auto guard = [&](int depth, json::parse_event_t event, json& parsed) {
    using E = json::parse_event_t;
    if ((event == E::object_start || event == E::array_start) && depth > kMaxJsonDepth) {
      const std::string top = at.empty() || at.front().array ? "" : "/" + pointer_token(at.front().key);
      const std::string msg = "nested deeper than " + std::to_string(kMaxJsonDepth) + " levels";
      throw ApiError(400, "the body is " + msg + "; a spec needs at most 4",
                     json::array({{{"path", top}, {"message", msg}}}));
    }
    if (event == E::object_start || event == E::array_start) at.push_back({event == E::array_start, "", 0});
    if (event == E::key && !at.empty() && parsed.is_string()) at.back().key = parsed.get<std::string>();
    if (event == E::object_end || event == E::array_end) at.pop_back();
    if ((event == E::value || event == E::object_end || event == E::array_end) && !at.empty() && at.back().array)
      ++at.back().index;
    return true;
  };
  try {
    return json::parse(text, guard);
  } catch (const json::out_of_range& e) {  // 406: a number that does not fit
    const std::string msg = "the number is too large for a double (at most about 1.8e308)";
    throw ApiError(400, "the body has a number too large: " + (at.empty() ? std::string("the body") : path()),
                   json::array({{{"path", path()}, {"message", msg}}}));
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    if (auto close = what.find("] "); !what.empty() && what[0] == '[' && close != std::string::npos)
      what = what.substr(close + 2);
    throw ApiError(400, "the body is not valid JSON: " + what);
  }
}

void send_error(Response& res, const ApiError& e) { send_json(res, e.status, e.body()); }

void send_error(Response& res, int status, const std::string& message) {
  send_error(res, ApiError(status, message));
}

// Positive integer ids; anything else cannot name a job.
std::int64_t parse_id(const std::string& text) {
  const auto id = whole_number_in<std::int64_t>(text, 1, std::numeric_limits<std::int64_t>::max());
  if (!id) throw ApiError(404, "no job \"" + text + "\": job ids are positive integers");
  return *id;
}

std::string job_not_found(std::int64_t id) { return "no job " + std::to_string(id); }

// An integer query parameter in [lo, hi], or fallback when absent.
long query_int(const Request& req, const char* name, long fallback, long lo, long hi) {
  if (!req.has_param(name)) return fallback;
  const std::string text = req.get_param_value(name);
  const auto v = whole_number_in(text, lo, hi);
  if (!v) {
    const std::string msg = "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got \"" +
                            text + "\"";
    throw ApiError(400, std::string("bad query parameter ") + name + ": " + msg,
                   json::array({{{"path", std::string("/query/") + name}, {"message", msg}}}));
  }
  return *v;
}

std::string query_choice(const Request& req, const char* name, const std::string& fallback,
                         const std::vector<std::string>& choices) {
  if (!req.has_param(name)) return fallback;
  const std::string v = req.get_param_value(name);
  if (std::find(choices.begin(), choices.end(), v) == choices.end()) {
    const std::string msg = "expected one of " + join(choices, ", ") + ", got \"" + v + "\"";
    throw ApiError(400, std::string("bad query parameter ") + name + ": " + msg,
                   json::array({{{"path", std::string("/query/") + name}, {"message", msg}}}));
  }
  return v;
}

// A number query parameter in [lo, hi], or fallback when absent.
double query_number(const Request& req, const char* name, double fallback, double lo, double hi) {
  if (!req.has_param(name)) return fallback;
  const std::string text = req.get_param_value(name);
  const auto v = number_in(text, lo, hi);
  if (!v) {
    std::ostringstream msg;
    msg << "expected a number in [" << lo << ", " << hi << "], got \"" << text << "\"";
    throw ApiError(400, std::string("bad query parameter ") + name + ": " + msg.str(),
                   json::array({{{"path", std::string("/query/") + name}, {"message", msg.str()}}}));
  }
  return *v;
}

// Every query parameter must be one of known: a misspelt one is an error, not ignored.
void check_query_names(const Request& req, const std::vector<std::string>& known) {
  for (const auto& [name, value] : req.params)
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      const std::string msg = "unknown query parameter; known: " + join(known, ", ");
      throw ApiError(400, "bad query parameter " + name + ": " + msg,
                     json::array({{{"path", "/query/" + name}, {"message", msg}}}));
    }
}

void put_number(std::string& out, double x) {
  if (!std::isfinite(x)) {
    out += "null";
    return;
  }
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, x);
  out.append(buf, r.ptr);
}

std::string media_type(const std::string& content_type) {
  std::string t = content_type.substr(0, content_type.find(';'));
  t.erase(0, t.find_first_not_of(" \t"));
  t.erase(t.find_last_not_of(" \t") + 1);
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  return t;
}

const char* mime_type(const std::filesystem::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html" || ext == ".htm") return "text/html; charset=utf-8";
  // Not text/javascript: httplib 0.11 compresses text/* answers with brotli at its best
  // (slowest) quality, 6 s for the 1.4 MB of three.js on this machine; application/
  // javascript with a charset it leaves alone.
  if (ext == ".js" || ext == ".mjs") return "application/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".txt" || ext == ".csv") return "text/plain; charset=utf-8";
  if (ext == ".wasm") return "application/wasm";
  return "application/octet-stream";
}

// Start of the request being answered on this thread, for the latency metric.
thread_local Clock::time_point t_request_start;
thread_local bool t_request_timed = false;

std::string sse_event(const JobEvent& e) { return "event: " + e.name + "\ndata: " + e.data + "\n\n"; }

}  // namespace

HttpApi::HttpApi(JobStore& store, JobQueue& queue, Executor& executor, EventHub& hub, RenderService& render,
                 ApiOptions options)
    : store_(store),
      queue_(queue),
      executor_(executor),
      hub_(hub),
      render_(render),
      options_(std::move(options)),
      streams_(options_.max_event_streams, options_.max_event_streams_per_user) {
  if (options_.rate_limit > 0) limiter_ = std::make_unique<RateLimiter>(options_.rate_limit);
}

struct HttpApi::Impl {
  using Handler = void (*)(HttpApi&, const Request&, Response&, const std::string& id_text, const Caller&);

  // Every route: its pattern (for metrics and 405 answers), a regex for its path with the
  // job id as the first group, and a handler per method.
  struct Route {
    const char* pattern;
    std::regex path;
    std::vector<std::pair<std::string, Handler>> methods;
    bool open = false;  // answered without a token also when auth is on
  };
  static const std::vector<Route>& routes();

  static const Route* find_route(const std::string& path, std::string* id_text = nullptr) {
    std::smatch m;
    for (const Route& r : routes())
      if (std::regex_match(path, m, r.path)) {
        if (id_text) *id_text = m.size() > 1 ? m[1].str() : std::string();
        return &r;
      }
    return nullptr;
  }

  static std::string allowed(const Route& r) {
    std::string out;
    for (const auto& [method, h] : r.methods) out += (out.empty() ? "" : ", ") + method;
    return out;
  }

  // The one entry for every request: the route's handler, or 405, static files, 404.
  // Whatever is thrown becomes a JSON error answer.
  static void dispatch(HttpApi& api, const Request& req, Response& res) {
    try {
      check_origin(api, req);
      std::string id_text;
      const Route* r = find_route(req.path, &id_text);
      const std::optional<Caller> caller = identify(api, req, !r || r->open);
      // Health, the OpenAPI document and the dashboard's files are never throttled: they
      // cost little, and a client flooding with bad tokens must not take them from everyone.
      if (r && !r->open) throttle(api, holder(api, req, caller), res);
      if (!caller) throw unauthorized(req, res);
      if (r) {
        const std::string method = req.method == "HEAD" ? "GET" : req.method;
        for (const auto& [m, handler] : r->methods)
          if (m == method) {
            if (method != "GET") check_form_type(req);
            return handler(api, req, res, id_text, *caller);
          }
        res.set_header("Allow", allowed(*r));
        throw ApiError(405, "method " + req.method + " is not allowed on " + r->pattern + "; allowed: " + allowed(*r));
      }
      if ((req.method == "GET" || req.method == "HEAD") && req.path.rfind("/api/", 0) != 0 &&
          serve_static(api, req, res))
        return;
      throw ApiError(404, "no route " + req.method + " " + req.path + "; the API is under /api/v1 (docs/api.md)");
    } catch (const ApiError& e) {
      send_error(res, e);
    } catch (const RequestError& e) {
      send_json(res, 400, e.body());
    } catch (const QueueFull& e) {
      // A count stays an integer in the answer.
      const bool whole = e.limit == std::floor(e.limit) && e.limit < 9e15;
      send_error(res, ApiError(429, e.what()).with_limit(e.name, whole ? json(std::int64_t(e.limit)) : json(e.limit)));
    } catch (const std::bad_alloc&) {
      send_error(res, 500, "out of memory while answering");
    } catch (const std::exception& e) {
      send_error(res, 500, std::string("internal error: ") + e.what());
    } catch (...) {
      send_error(res, 500, "internal error of unknown kind");
    }
  }

  // With auth off, or on an open path, everyone is an anonymous admin with the daemon's
  // limits; with auth on, the user of the bearer token, or nothing for a missing or
  // wrong token (or one of a revoked user).
  static std::optional<Caller> identify(HttpApi& api, const Request& req, bool open) {
    Caller c;
    c.limits = api.options_.limits;
    if (!api.options_.auth || open) return c;
    const std::string header = req.get_header_value("Authorization");
    constexpr std::string_view scheme = "Bearer ";
    if (header.size() <= scheme.size() || !std::equal(scheme.begin(), scheme.end(), header.begin(), [](char a, char b) {
          return std::tolower(static_cast<unsigned char>(a)) == std::tolower(static_cast<unsigned char>(b));
        }))
      return std::nullopt;
    const auto parts = parse_token(std::string_view(header).substr(scheme.size()));
    if (!parts) return std::nullopt;
    const auto found = api.store_.user_by_token(parts->id);
    if (!found || !token_matches(found->second, parts->secret)) return std::nullopt;
    const UserRecord& u = found->first;
    c.name = u.name;
    c.admin = u.admin;
    if (u.quota.max_jobs) c.limits.max_jobs = static_cast<std::size_t>(*u.quota.max_jobs);
    if (u.quota.max_particles) c.limits.max_particles = static_cast<int>(*u.quota.max_particles);
    if (u.quota.max_simulated_us) c.limits.max_simulated_us = *u.quota.max_simulated_us;
    return c;
  }

  // The client a request counts against: its user, or its address (the one a trusted proxy
  // names in X-Forwarded-For, else the peer's).
  static std::string holder(HttpApi& api, const Request& req, const std::optional<Caller>& caller) {
    if (caller && caller->name) return "user " + *caller->name;
    return "address " + client_address(api.options_.trusted_proxies, req.remote_addr,
                                       req.get_header_value("X-Forwarded-For"));
  }

  // Against DNS rebinding and cross-site forms (auth is off on loopback): the Host must be
  // a name of this daemon, a state-changing request from a browser must come from a page
  // of this daemon, and the API takes no body a plain HTML form can send.
  static void check_origin(HttpApi& api, const Request& req) {
    const std::string host = req.get_header_value("Host");
    if (req.has_header("Host") && !host_allowed(host, api.options_.allowed_hosts))
      throw ApiError(421, "the Host \"" + host.substr(0, 100) +
                              "\" is not a name of this daemon; add it with --allowed-hosts if it is");
    if (req.method == "GET" || req.method == "HEAD") return;
    if (req.has_header("Origin")) {
      const std::string origin = req.get_header_value("Origin");
      if (!origin_allowed(origin, host, api.options_.allowed_hosts))
        throw ApiError(403, "a " + req.method + " from the page of another site (Origin \"" + origin.substr(0, 100) +
                                "\") is refused");
    } else if (req.get_header_value("Sec-Fetch-Site") == "cross-site") {
      throw ApiError(403, "a cross-site " + req.method + " is refused");
    }
  }

  // What an HTML form can send (urlencoded, multipart, a text/plain body) is no API request;
  // a request without a body may name any type (some clients send text/plain).
  static void check_form_type(const Request& req) {
    const std::string type = media_type(req.get_header_value("Content-Type"));
    if (type == "application/x-www-form-urlencoded" || type == "multipart/form-data" ||
        (type == "text/plain" && !req.body.empty()))
      throw ApiError(400, "Content-Type " + type + " is not accepted: the API takes application/json bodies",
                     json::array({{{"path", "/headers/Content-Type"}, {"message", "an HTML form's type"}}}));
  }

  static ApiError unauthorized(const Request& req, Response& res) {
    const bool sent = req.has_header("Authorization");
    res.set_header("WWW-Authenticate", sent ? "Bearer realm=\"magalign\", error=\"invalid_token\""
                                            : "Bearer realm=\"magalign\"");
    return ApiError(401, sent ? "the API token is not valid (mistyped, replaced or revoked); send "
                                "Authorization: Bearer TOKEN with a current one"
                              : "this needs an API token: send Authorization: Bearer TOKEN (an admin prints "
                                "one with magalignd user add NAME)");
  }

  static void throttle(HttpApi& api, const std::string& client, Response& res) {
    if (!api.limiter_) return;
    const double wait_s = api.limiter_->admit(client);
    if (wait_s <= 0) return;
    res.set_header("Retry-After", std::to_string(static_cast<long>(std::ceil(wait_s))));
    throw ApiError(429, "too many requests: more than rate_limit = " + std::to_string(api.options_.rate_limit) +
                            " per second from " + client + "; retry after the Retry-After seconds")
        .with_limit("rate_limit", api.options_.rate_limit);
  }

  // A job or sweep, when it exists and the caller may see it (its owner, or an admin);
  // else 404.
  template <class Record>
  static Record visible(const Caller& caller, std::optional<Record> record, const std::string& kind, std::int64_t id) {
    const std::string what = kind + " " + std::to_string(id);
    // Another user's is answered as one that does not exist: ids tell nothing.
    if (!record || (!caller.admin && record->owner != caller.name)) throw ApiError(404, "no " + what);
    return std::move(*record);
  }

  static JobRecord must_find(HttpApi& api, const Caller& caller, std::int64_t id) {
    return visible(caller, api.store_.job(id), "job", id);
  }

  static void submit(HttpApi& api, const Request& req, Response& res, const std::string&, const Caller& caller) {
    if (api.shutting_down_) throw ApiError(503, "the daemon is shutting down; submit again once it is back");
    const Submission sub = parse_submission(json_body(api, req), caller.limits);
    const std::int64_t id = api.store_.create_job(sub.spec.name, spec_to_json(sub.spec).dump(), sub.priority,
                                                  caller.limits.max_queued_jobs, caller.name,
                                                  caller.name ? caller.limits.max_jobs : 0, sub.resources,
                                                  sub.sphere_steps, caller.limits.max_user_sphere_steps);
    // Read before a worker can take it: the answer is the job as submitted.
    const json answer = job_to_json(must_find(api, caller, id));
    api.queue_.push(id, sub.priority, caller.name.value_or(""));
    res.set_header("Location", "/api/v1/jobs/" + std::to_string(id));
    send_json(res, 201, answer);
  }

  // A JSON body within max_body_bytes, or ApiError.
  static json json_body(HttpApi& api, const Request& req) {
    const std::string type = req.get_header_value("Content-Type");
    if (media_type(type) != "application/json")
      throw ApiError(400, "Content-Type must be application/json, got " + (type.empty() ? "none" : "\"" + type + "\""));
    const auto max = api.options_.limits.max_body_bytes;
    if (req.body.size() > max)
      throw ApiError(400, "the body is larger than max_body_bytes = " + std::to_string(max) + " bytes")
          .with_limit("max_body_bytes", max);
    return parse_body(req.body);
  }

  static void list(HttpApi& api, const Request& req, Response& res, const std::string&, const Caller& caller) {
    std::optional<JobState> state;
    if (req.has_param("state")) {
      std::vector<std::string> names;
      for (JobState s : kAllJobStates) names.push_back(job_state_name(s));
      state = parse_job_state(query_choice(req, "state", "", names));
    }
    const long limit = query_int(req, "limit", 50, 1, 1000);
    const long offset = query_int(req, "offset", 0, 0, 1L << 40);
    const auto page = api.store_.list_jobs(state, static_cast<int>(limit), offset,
                                           caller.admin ? std::nullopt : caller.name);
    json jobs = json::array();
    for (const auto& j : page.jobs) jobs.push_back(job_to_json(j));
    send_json(res, 200, {{"jobs", jobs}, {"total", page.total}, {"limit", limit}, {"offset", offset}});
  }

  static void get(HttpApi& api, const Request&, Response& res, const std::string& id_text, const Caller& caller) {
    const std::int64_t id = parse_id(id_text);
    json answer = job_to_json(must_find(api, caller, id));
    answer.update(api.executor_.job_json(id));
    send_json(res, 200, answer);
  }

  // A running job is only asked to stop (it ends at its next poll, within a second): the
  // answer does not wait for that. 202 then, with "cancel_requested"; the final state comes
  // on the job's event stream.
  static void cancel(HttpApi& api, const Request&, Response& res, const std::string& id_text, const Caller& caller) {
    const std::int64_t id = parse_id(id_text);
    must_find(api, caller, id);
    bool requested = false;
    switch (api.store_.cancel_if_queued(id)) {
      case JobStore::CancelResult::not_found:
        throw ApiError(404, job_not_found(id));
      case JobStore::CancelResult::cancelled:
        api.queue_.remove(id);
        break;
      case JobStore::CancelResult::running:
        requested = api.executor_.cancel(id);  // false: it has just ended
        break;
      case JobStore::CancelResult::already_cancelled:
        break;
      case JobStore::CancelResult::finished: {
        const JobRecord job = must_find(api, caller, id);
        throw ApiError(409, "job " + std::to_string(id) + " has already " + job_state_name(job.state) +
                                "; only queued or running jobs can be cancelled");
      }
    }
    json answer = job_to_json(must_find(api, caller, id));
    if (requested) answer["cancel_requested"] = true;
    send_json(res, requested ? 202 : 200, answer);
  }

  static void remove(HttpApi& api, const Request&, Response& res, const std::string& id_text, const Caller& caller) {
    const std::int64_t id = parse_id(id_text);
    must_find(api, caller, id);
    switch (api.store_.delete_job(id)) {
      case JobStore::DeleteResult::not_found:
        throw ApiError(404, job_not_found(id));
      case JobStore::DeleteResult::not_finished: {
        auto job = api.store_.job(id);
        throw ApiError(409, "job " + std::to_string(id) + " is " + (job ? job_state_name(job->state) : "not finished") +
                                "; only finished jobs can be deleted (cancel it first)");
      }
      case JobStore::DeleteResult::deleted:
        send_json(res, 200, {{"deleted", id}});
        return;
    }
  }

  static void series(HttpApi& api, const Request& req, Response& res, const std::string& id_text, const Caller& caller) {
    const std::int64_t id = parse_id(id_text);
    const std::string stage_text = query_choice(req, "stage", "alignment", {"alignment", "packing"});
    const std::string format = query_choice(req, "format", "json", {"json", "csv"});
    const long offset = query_int(req, "offset", 0, 0, 1L << 40);
    // JSON in pages of at most kMaxSeriesPage rows (next_offset: where the next starts); the
    // CSV file whole, streamed a page at a time: neither holds a long series in memory.
    const long limit = query_int(req, "limit", kSeriesPage, 1, kMaxSeriesPage);
    must_find(api, caller, id);
    const Stage stage = stage_text == "packing" ? Stage::packing : Stage::alignment;
    if (format == "csv") {
      res.status = 200;
      res.set_header("Content-Disposition", "inline; filename=\"job-" + std::to_string(id) + "-" +
                                                (stage == Stage::packing ? "packing_series" : "series") + ".csv\"");
      auto next = std::make_shared<std::int64_t>(offset);
      auto header = std::make_shared<bool>(true);
      res.set_chunked_content_provider("text/csv", [&api, id, stage, next, header](std::size_t, httplib::DataSink& sink) {
        std::string text;
        if (*header) text = series_csv_header() + "\n", *header = false;
        const std::vector<Sample> rows = api.store_.series(id, stage, *next, kSeriesPage);
        for (const Sample& s : rows) append_series_csv_row(text, s);
        *next += static_cast<std::int64_t>(rows.size());
        if (!text.empty() && !sink.write(text.data(), text.size())) return false;
        if (rows.size() < static_cast<std::size_t>(kSeriesPage)) sink.done();
        return true;
      });
      return;
    }
    const std::vector<Sample> rows = api.store_.series(id, stage, offset, limit);
    const long total = api.store_.series_count(id, stage);
    // Written by hand: a long series as a json tree costs far more than the text.
    std::string out = "{\"job_id\":" + std::to_string(id) + ",\"stage\":\"" + stage_text + "\",\"columns\":[\"t_s\",\"step\"";
    for (const auto& c : kSeriesValueColumns) out += std::string(",\"") + c.name + "\"";
    out += "],\"rows\":[";
    out.reserve(out.size() + rows.size() * 17 * 24);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Sample& s = rows[i];
      out += i ? ",[" : "[";
      put_number(out, s.t_s);
      out += ',' + std::to_string(s.step);
      for (const auto& c : kSeriesValueColumns) {
        out += ',';
        put_number(out, s.*(c.member));
      }
      out += ']';
    }
    const long end = offset + static_cast<long>(rows.size());
    out += "],\"offset\":" + std::to_string(offset) + ",\"limit\":" + std::to_string(limit) +
           ",\"next_offset\":" + (end < total ? std::to_string(end) : std::string("null")) +
           ",\"total\":" + std::to_string(total) + "}\n";
    res.status = 200;
    res.set_content(out, "application/json");
  }

  static void summary(HttpApi& api, const Request&, Response& res, const std::string& id_text, const Caller& caller) {
    const JobRecord job = must_find(api, caller, parse_id(id_text));
    if (job.state != JobState::succeeded || !job.summary_json) {
      const char* why = job.state == JobState::failed      ? "it failed (its error says why)"
                        : job.state == JobState::cancelled ? "it was cancelled"
                        : job.state == JobState::running   ? "it is still running"
                                                           : "it is queued";
      throw ApiError(404, "job " + std::to_string(job.id) + " has no summary: " + why);
    }
    send_json(res, 200, json::parse(*job.summary_json), 2);  // read by people with curl
  }

  static void packing(HttpApi& api, const Request&, Response& res, const std::string& id_text, const Caller& caller) {
    const std::int64_t id = parse_id(id_text);
    must_find(api, caller, id);
    auto blob = api.store_.packing(id);
    if (!blob) throw ApiError(404, "job " + std::to_string(id) + " has no packing yet: stage 1 has not ended");
    res.status = 200;
    res.set_header("Content-Disposition", "attachment; filename=\"job-" + std::to_string(id) + "-packing.bin\"");
    res.set_content(*blob, "application/octet-stream");
  }

  // The job's model as a LAMMPS deck, with its bed once it has one (docs/lammps.md). Built
  // here: one placement and one force evaluation, of the order of the packing's own read.
  static void export_lammps(HttpApi& api, const Request&, Response& res, const std::string& id_text,
                            const Caller& caller) {
    const std::int64_t id = parse_id(id_text);
    const JobRecord job = must_find(api, caller, id);
    const auto checkpoint = api.store_.checkpoint(id);
    DeckFiles files;
    try {
      files = lammps_deck_of_run(parse_spec(json::parse(job.spec_json)), api.store_.packing(id).value_or(""),
                                 checkpoint ? checkpoint->blob : "", nullptr);
    } catch (const std::invalid_argument& e) {
      throw ApiError(400, e.what());
    }
    const std::string folder = "job-" + std::to_string(id) + "-lammps";
    res.status = 200;
    res.set_header("Content-Disposition", "attachment; filename=\"" + folder + ".tar\"");
    res.set_content(tar_archive(files, folder), "application/x-tar");
  }

  static std::int64_t parse_sweep_id(const std::string& text) {
    const auto id = whole_number_in<std::int64_t>(text, 1, std::numeric_limits<std::int64_t>::max());
    if (!id) throw ApiError(404, "no sweep \"" + text + "\": sweep ids are positive integers");
    return *id;
  }

  static SweepRecord must_find_sweep(HttpApi& api, const Caller& caller, std::int64_t id) {
    return visible(caller, api.store_.sweep(id), "sweep", id);
  }

  static void submit_sweep(HttpApi& api, const Request& req, Response& res, const std::string&, const Caller& caller) {
    if (api.shutting_down_) throw ApiError(503, "the daemon is shutting down; submit again once it is back");
    const SweepRequest sweep = parse_sweep(json_body(api, req), caller.limits);
    NewSweep rows{sweep.name, sweep.definition.dump(), sweep.packings, sweep.priority, {}};
    double work = 0;
    for (const SweepPoint& p : sweep.points) {
      rows.jobs.push_back({p.spec.name, spec_to_json(p.spec).dump(), p.values.dump(), p.packing_from, p.sphere_steps});
      work += p.sphere_steps;
    }
    if (work > caller.limits.max_user_sphere_steps)  // more than could ever be queued at once
      throw ApiError(400, "over a limit: the sweep's points would need about " + json(work).dump() +
                              " sphere-steps together, over the daemon's limit max_user_sphere_steps = " +
                              json(caller.limits.max_user_sphere_steps).dump())
          .with_limit("max_user_sphere_steps", caller.limits.max_user_sphere_steps);
    const CreatedSweep created = api.store_.create_sweep(rows, caller.limits.max_queued_jobs, caller.name,
                                                         caller.name ? caller.limits.max_jobs : 0,
                                                         caller.limits.max_user_sphere_steps);
    const json answer = sweep_to_json(must_find_sweep(api, caller, created.id));
    // The jobs that pack their own bed start now; the others once that bed is stored.
    for (std::size_t i = 0; i < sweep.points.size(); ++i)
      if (!sweep.points[i].packing_from) api.queue_.push(created.job_ids[i], sweep.priority, caller.name.value_or(""));
    res.set_header("Location", "/api/v1/sweeps/" + std::to_string(created.id));
    send_json(res, 201, answer);
  }

  static void list_sweeps(HttpApi& api, const Request& req, Response& res, const std::string&, const Caller& caller) {
    const long limit = query_int(req, "limit", 20, 1, 200);
    const long offset = query_int(req, "offset", 0, 0, 1L << 40);
    json sweeps = json::array();
    for (const auto& s : api.store_.list_sweeps(static_cast<int>(limit), offset,
                                                caller.admin ? std::nullopt : caller.name))
      sweeps.push_back(sweep_to_json(s));
    send_json(res, 200, {{"sweeps", sweeps}, {"limit", limit}, {"offset", offset}});
  }

  static void get_sweep(HttpApi& api, const Request& req, Response& res, const std::string& id_text,
                        const Caller& caller) {
    const std::int64_t id = parse_sweep_id(id_text);
    const std::string format = query_choice(req, "format", "json", {"json", "csv"});
    const SweepRecord sweep = must_find_sweep(api, caller, id);
    if (format == "json") return send_json(res, 200, sweep_to_json(sweep));
    std::ostringstream os;
    sweep_table_of(sweep).write_csv(os);
    res.status = 200;
    res.set_header("Content-Disposition", "inline; filename=\"sweep-" + std::to_string(id) + ".csv\"");
    res.set_content(os.str(), "text/csv");
  }

  // As cancel, for every job of the sweep that has not finished; the queued ones first, so
  // that no worker freed by a running one starts another job of the sweep.
  static void cancel_sweep(HttpApi& api, const Request&, Response& res, const std::string& id_text,
                           const Caller& caller) {
    const std::int64_t id = parse_sweep_id(id_text);
    std::vector<std::int64_t> running;
    for (const SweepJob& j : must_find_sweep(api, caller, id).jobs) {
      if (is_finished(j.state)) continue;
      const auto result = api.store_.cancel_if_queued(j.id);
      if (result == JobStore::CancelResult::cancelled) api.queue_.remove(j.id);
      else if (result == JobStore::CancelResult::running) running.push_back(j.id);
    }
    bool requested = false;
    for (const std::int64_t j : running) requested = api.executor_.cancel(j) || requested;
    json answer = sweep_to_json(must_find_sweep(api, caller, id));
    if (requested) answer["cancel_requested"] = true;
    send_json(res, requested ? 202 : 200, answer);
  }

  static void snapshots(HttpApi& api, const Request&, Response& res,
                        const std::string& id_text, const Caller& caller) {
    const std::int64_t id = parse_id(id_text);
    must_find(api, caller, id);
    json list = json::array();
    const auto frames = api.store_.frames(id);
    for (std::size_t i = 0; i < frames.size(); ++i) list.push_back(snapshot_json(id, i, frames[i]));
    send_json(res, 200, {{"job_id", id}, {"snapshots", list}});
  }

  // Pictures answer at once (DESIGN §9): the render thread gets kPictureBudget to draw one,
  // which covers a snapshot-sized picture of a small bed (0.05 s for 300 spheres at
  // 640 x 480, docs/PERFORMANCE.md) and holds an HTTP thread a tenth of a second at most.
  // Otherwise 202: the drawing goes on, and the retry finds it (or its error) kept.
  static constexpr std::chrono::milliseconds kPictureBudget{100};
  static constexpr int kPictureRetryAfterS = 1;

  static void send_picture(HttpApi& api, Response& res, std::int64_t id, long step, const RenderOptions& o,
                           bool store) {
    std::optional<std::string> png;
    try {
      png = api.render_.picture(id, step, o, store, kPictureBudget);
    } catch (const RenderBusy& e) {
      res.set_header("Retry-After", std::to_string(kPictureRetryAfterS));
      throw ApiError(503, std::string("the renderer is busy: ") + e.what() + "; ask again in a moment");
    } catch (const FrameGone& e) {
      throw ApiError(404, std::string(e.what()) + " (the job was deleted or started over)");
    } catch (const std::invalid_argument& e) {
      throw ApiError(400, e.what());
    } catch (const RenderError& e) {
      throw ApiError(500, std::string("cannot draw the picture: ") + e.what());
    }
    if (!png) {
      res.set_header("Retry-After", std::to_string(kPictureRetryAfterS));
      return send_json(res, 202,
                       {{"status", "drawing"},
                        {"message", "the picture is being drawn; ask again after Retry-After seconds"},
                        {"retry_after_s", kPictureRetryAfterS}});
    }
    send_png(res, std::move(*png));
  }

  static void send_png(Response& res, std::string png) {
    res.status = 200;
    res.set_header("Cache-Control", "no-cache");
    res.set_content(std::move(png), "image/png");
  }

  // The n-th frame of a job (as GET /snapshots numbers them), or 404.
  static StoredFrame frame_at(HttpApi& api, std::int64_t id, const std::string& text, const char* what) {
    const auto frames = api.store_.frames(id);
    const auto found = frames.empty() ? std::nullopt : whole_number_in<std::size_t>(text, 0, frames.size() - 1);
    if (!found)
      throw ApiError(404, "job " + std::to_string(id) + " has no " + what + " \"" + text + "\": it has " +
                              std::to_string(frames.size()) + (frames.empty() ? " (they begin with stage 2)" :
                              ", numbered 0 to " + std::to_string(frames.size() - 1)));
    return frames[*found];
  }

  static Frame frame_of(HttpApi& api, std::int64_t id, long step) {
    const auto blob = api.store_.frame_blob(id, step);
    if (!blob) throw ApiError(404, "job " + std::to_string(id) + " has no frame at step " + std::to_string(step) +
                                       " any more (the job was deleted or started over)");
    return decode_frame(*blob);
  }

  // An answer the browser keeps and asks again for with If-None-Match (frames do not change
  // but a job started over has new ones under the same numbers): 304 when it is the same.
  static void send_cached(const Request& req, Response& res, std::string body, const char* type) {
    const std::string etag = "\"" + std::to_string(std::hash<std::string>{}(body)) + "-" + std::to_string(body.size()) +
                             "\"";
    res.set_header("ETag", etag);
    res.set_header("Cache-Control", "private, no-cache");
    if (req.get_header_value("If-None-Match") == etag) {
      res.status = 304;
      return;
    }
    res.status = 200;
    res.set_content(std::move(body), type);
  }

  // GET /jobs/{id}/frames/{n}[?format=]: the frame for the viewer or another program.
  static void frame(HttpApi& api, const Request& req, Response& res, const std::string& id_text, const Caller& caller) {
    const std::int64_t id = parse_id(id_text);
    check_query_names(req, {"format"});
    std::vector<std::string> names;
    for (FrameFormat f : {FrameFormat::viewer, FrameFormat::extxyz, FrameFormat::lammps_dump, FrameFormat::vtp})
      names.push_back(frame_format_name(f));
    const FrameFormat format = *parse_frame_format(query_choice(req, "format", "viewer", names));
    static const std::regex index_re("/api/v1/jobs/[^/]+/frames/([^/]+)");
    std::smatch m;
    std::regex_match(req.path, m, index_re);
    must_find(api, caller, id);
    const StoredFrame f = frame_at(api, id, m[1].str(), "frame");
    if (format != FrameFormat::viewer)
      res.set_header("Content-Disposition", "inline; filename=\"job-" + std::to_string(id) + "-frame-" + m[1].str() +
                                                "." + frame_format_extension(format) + "\"");
    send_cached(req, res, export_frame(frame_of(api, id, f.step), format), frame_format_media_type(format));
  }

  // GET /jobs/{id}/snapshots/{n}/pole-figure.png: drawn on the CPU here, no GL (a few tens
  // of milliseconds, docs/rendering.md).
  static void pole_figure_png(HttpApi& api, const Request& req, Response& res, const std::string& id_text,
                              const Caller& caller) {
    const std::int64_t id = parse_id(id_text);
    check_query_names(req, {"height"});
    const int height = static_cast<int>(query_int(req, "height", 600, kMinPoleFigureHeight, kMaxPoleFigureHeight));
    static const std::regex index_re("/api/v1/jobs/[^/]+/snapshots/([^/]+)/pole-figure\\.png");
    std::smatch m;
    std::regex_match(req.path, m, index_re);
    must_find(api, caller, id);
    const StoredFrame f = frame_at(api, id, m[1].str(), "snapshot");
    send_cached(req, res, encode_png(draw_pole_figure(pole_figure(frame_of(api, id, f.step)), height)), "image/png");
  }

  static void snapshot_png(HttpApi& api, const Request& req, Response& res,
                           const std::string& id_text, const Caller& caller) {
    const std::int64_t id = parse_id(id_text);
    static const std::regex index_re("/api/v1/jobs/[^/]+/snapshots/([^/]+)\\.png");
    std::smatch m;
    std::regex_match(req.path, m, index_re);
    must_find(api, caller, id);
    const long step = frame_at(api, id, m[1].str(), "snapshot").step;
    // Not drawn yet (the job is young): drawn now, ahead of the background work, and stored.
    if (auto png = api.store_.frame_png(id, step)) return send_png(res, std::move(*png));
    send_picture(api, res, id, step, snapshot_render_options(), true);
  }

  static void render_png(HttpApi& api, const Request& req, Response& res,
                         const std::string& id_text, const Caller& caller) {
    const std::int64_t id = parse_id(id_text);
    check_query_names(req, {"t", "view", "width", "height", "slab", "arrows", "legend"});
    RenderOptions o;
    std::vector<std::string> views;
    for (View v : {View::iso, View::front, View::top}) views.push_back(view_name(v));
    o.view = *parse_view(query_choice(req, "view", "iso", views));
    o.width = static_cast<int>(query_int(req, "width", 1024, kMinImageSide, kMaxImageSide));
    o.height = static_cast<int>(query_int(req, "height", 1024, kMinImageSide, kMaxImageSide));
    o.slab_d = query_number(req, "slab", 0, 0, 1e6);
    o.arrows = query_choice(req, "arrows", "0", {"0", "1"}) == "1";
    o.legend = query_choice(req, "legend", "1", {"0", "1"}) == "1";
    const double t = query_number(req, "t", std::numeric_limits<double>::infinity(), 0,
                                  std::numeric_limits<double>::infinity());
    must_find(api, caller, id);
    const auto frames = api.store_.frames(id);
    if (frames.empty())
      throw ApiError(404, "job " + std::to_string(id) + " has no frames yet: they begin with stage 2");
    // The nearest frame in time; without t, the latest.
    auto nearest = frames.begin();
    for (auto f = frames.begin(); f != frames.end(); ++f)
      if (std::abs(f->t_s - t) < std::abs(nearest->t_s - t) || std::isinf(t)) nearest = f;
    res.set_header("X-Frame-Step", std::to_string(nearest->step));
    std::string t_text;  // shortest round trip: std::to_string's six decimals read 0 below 0.5 us
    put_number(t_text, nearest->t_s);
    res.set_header("X-Frame-Time-S", t_text);
    send_picture(api, res, id, nearest->step, o, false);
  }

  static void events(HttpApi& api, const Request& req, Response& res, const std::string& id_text,
                     const Caller& caller) {
    const std::int64_t id = parse_id(id_text);
    must_find(api, caller, id);
    std::string full;
    auto slot = api.streams_.acquire(holder(api, req, caller), &full);
    if (!slot) {
      res.set_header("Retry-After", "5");
      const int limit = full == "max_event_streams" ? api.streams_.total() : api.streams_.per_holder();
      throw ApiError(503, "too many open event streams: " + full + " = " + std::to_string(limit) +
                              "; close one, or poll GET /api/v1/jobs/" + std::to_string(id) + ", and retry later")
          .with_limit(full, limit);
    }
    // Subscribe first, then read the job: no change can fall between the two.
    auto sub = api.hub_.subscribe(id);
    auto job = api.store_.job(id);
    if (!job) {
      api.hub_.unsubscribe(id, sub);
      throw ApiError(404, job_not_found(id));
    }
    struct Stream {
      std::shared_ptr<void> slot;
      std::shared_ptr<EventHub::Subscription> sub;
      std::string first;
      bool first_final = false;
      Clock::time_point last_write = Clock::now();
    };
    auto st = std::make_shared<Stream>();
    st->slot = std::move(slot);
    st->sub = sub;
    const Transition last = job->transitions.empty() ? Transition{job->state, job->created_ms, ""} : job->transitions.back();
    JobRecord now = *job;
    st->first = sse_event({"state", state_event_json(now, Transition{job->state, last.at_ms, last.note}).dump(), false});
    st->first_final = is_finished(job->state);
    const auto keep_alive = api.options_.keep_alive_every;
    res.status = 200;
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    res.set_chunked_content_provider(
        "text/event-stream",
        [st, keep_alive](std::size_t, httplib::DataSink& sink) {
          auto write = [&](const std::string& text) {
            st->last_write = Clock::now();
            return sink.write(text.data(), text.size());
          };
          if (!st->first.empty()) {
            const std::string first = std::move(st->first);
            st->first.clear();
            if (!write(first)) return false;
            if (st->first_final) {
              sink.done();
              return true;
            }
          }
          const auto events = st->sub->wait(std::chrono::milliseconds(500));
          for (const JobEvent& e : events) {
            if (!write(sse_event(e))) return false;
            if (e.final) {
              sink.done();
              return true;
            }
          }
          if (events.empty() && st->sub->closed()) {
            sink.done();
            return true;
          }
          if (Clock::now() - st->last_write >= keep_alive && !write(": keep-alive\n\n")) return false;
          return true;
        },
        [&hub = api.hub_, id, st](bool) { hub.unsubscribe(id, st->sub); });
  }

  static void presets(HttpApi&, const Request&, Response& res, const std::string&, const Caller&) {
    json list = json::array();
    for (const Preset& p : magalign::presets())
      list.push_back({{"name", p.name}, {"description", p.description}, {"spec", spec_to_json(parse_spec(p.overlay))}});
    send_json(res, 200, {{"presets", list}});
  }

  static void me(HttpApi& api, const Request&, Response& res, const std::string&, const Caller& caller) {
    send_json(res, 200,
              {{"auth", api.options_.auth},
               {"user", caller.name ? json(*caller.name) : json(nullptr)},
               {"admin", caller.admin},
               {"quota",
                {{"max_jobs", caller.limits.max_jobs},
                 {"max_particles", caller.limits.max_particles},
                 {"max_simulated_us", caller.limits.max_simulated_us}}}});
  }

  static double uptime_s(const HttpApi& api) {
    return std::chrono::duration<double>(Clock::now() - api.started_).count();
  }

  static void health(HttpApi& api, const Request&, Response& res, const std::string&, const Caller&) {
    json answer = {{"status", "ok"},
                   {"version", api.options_.version},
                   {"uptime_s", uptime_s(api)},
                   {"queue_depth", api.queue_.size()},
                   {"busy_workers", api.executor_.busy()},
                   {"workers", api.executor_.size()}};
    answer.update(api.executor_.health());
    send_json(res, 200, answer);
  }

  static void metrics(HttpApi& api, const Request&, Response& res, const std::string&, const Caller&) {
    std::ostringstream os;
    os.precision(9);
    os << "# HELP magalign_jobs Jobs in the store by state.\n# TYPE magalign_jobs gauge\n";
    for (const auto& [state, n] : api.store_.count_by_state())
      os << "magalign_jobs{state=\"" << job_state_name(state) << "\"} " << n << "\n";
    os << "# HELP magalign_queue_depth Jobs waiting for a worker.\n# TYPE magalign_queue_depth gauge\n"
       << "magalign_queue_depth " << api.queue_.size() << "\n"
       << "# HELP magalign_busy_workers Workers running a job.\n# TYPE magalign_busy_workers gauge\n"
       << "magalign_busy_workers " << api.executor_.busy() << "\n"
       << "# HELP magalign_workers Worker threads.\n# TYPE magalign_workers gauge\n"
       << "magalign_workers " << api.executor_.size() << "\n"
       << "# HELP magalign_particle_steps_per_second Bodies times steps per second of wall time, all workers, "
          "last 10 s.\n# TYPE magalign_particle_steps_per_second gauge\n"
       << "magalign_particle_steps_per_second " << api.executor_.particle_steps_per_s() << "\n"
       << "# HELP magalign_steps_total Simulation steps done since the daemon started.\n"
       << "# TYPE magalign_steps_total counter\n"
       << "magalign_steps_total " << api.executor_.steps_total() << "\n"
       << "# HELP magalign_render_queue_depth Pictures waiting for the render thread.\n"
       << "# TYPE magalign_render_queue_depth gauge\n"
       << "magalign_render_queue_depth " << api.render_.depth() << "\n"
       << "# HELP magalign_renders_total Pictures drawn since the daemon started.\n# TYPE magalign_renders_total counter\n"
       << "magalign_renders_total " << api.render_.rendered_total() << "\n"
       << "# HELP magalign_uptime_seconds Seconds since the daemon started.\n# TYPE magalign_uptime_seconds gauge\n"
       << "magalign_uptime_seconds " << uptime_s(api) << "\n"
       << api.executor_.metrics_text() << api.metrics_.prometheus_text();
    res.status = 200;
    res.set_content(os.str(), "text/plain; version=0.0.4; charset=utf-8");
  }

  static void openapi(HttpApi&, const Request&, Response& res, const std::string&, const Caller&) {
    res.status = 200;
    res.set_content(kOpenApiJson, "application/json");
  }

  // Static files of the web root; false when there is no such file.
  static bool serve_static(HttpApi& api, const Request& req, Response& res) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path root = fs::canonical(api.options_.web_root, ec);
    if (ec || !fs::is_directory(root, ec)) return false;
    std::string rel = req.path;
    if (rel.empty() || rel[0] != '/' || rel.find('\0') != std::string::npos) return false;
    rel.erase(0, 1);
    if (rel.empty() || rel.back() == '/') rel += "index.html";
    const fs::path relative = fs::path(rel).lexically_normal();
    if (relative.is_absolute() || relative.empty() || *relative.begin() == "..") return false;
    const fs::path file = fs::canonical(root / relative, ec);  // resolves symbolic links too
    if (ec) return false;
    auto [r_end, f_it] = std::mismatch(root.begin(), root.end(), file.begin(), file.end());
    if (r_end != root.end() || !fs::is_regular_file(file, ec)) return false;
    std::ifstream in(file, std::ios::binary);
    if (!in) return false;
    std::ostringstream body;
    body << in.rdbuf();
    res.status = 200;
    res.set_content(body.str(), mime_type(file));
    return true;
  }

  static std::string route_label(const Request& req, const Response& res) {
    if (const Route* r = find_route(req.path)) return r->pattern;
    if (res.status == 200 && req.path.rfind("/api/", 0) != 0) return "static";
    return "other";
  }
};

const std::vector<HttpApi::Impl::Route>& HttpApi::Impl::routes() {
  static const std::vector<Route> all = [] {
    const std::string id = "/api/v1/jobs/([^/]+)";
    return std::vector<Route>{
        {"/api/v1/jobs", std::regex("/api/v1/jobs"), {{"GET", list}, {"POST", submit}}},
        {"/api/v1/jobs/{id}", std::regex(id), {{"GET", get}, {"DELETE", remove}}},
        {"/api/v1/jobs/{id}/cancel", std::regex(id + "/cancel"), {{"POST", cancel}}},
        {"/api/v1/jobs/{id}/summary", std::regex(id + "/summary"), {{"GET", summary}}},
        {"/api/v1/jobs/{id}/series", std::regex(id + "/series"), {{"GET", series}}},
        {"/api/v1/jobs/{id}/packing", std::regex(id + "/packing"), {{"GET", packing}}},
        {"/api/v1/jobs/{id}/export/lammps", std::regex(id + "/export/lammps"), {{"GET", export_lammps}}},
        {"/api/v1/jobs/{id}/events", std::regex(id + "/events"), {{"GET", events}}},
        {"/api/v1/jobs/{id}/snapshots", std::regex(id + "/snapshots"), {{"GET", snapshots}}},
        {"/api/v1/jobs/{id}/snapshots/{n}.png", std::regex(id + "/snapshots/[^/]+\\.png"), {{"GET", snapshot_png}}},
        {"/api/v1/jobs/{id}/snapshots/{n}/pole-figure.png", std::regex(id + "/snapshots/[^/]+/pole-figure\\.png"),
         {{"GET", pole_figure_png}}},
        {"/api/v1/jobs/{id}/frames/{n}", std::regex(id + "/frames/[^/]+"), {{"GET", frame}}},
        {"/api/v1/jobs/{id}/render.png", std::regex(id + "/render\\.png"), {{"GET", render_png}}},
        {"/api/v1/sweeps", std::regex("/api/v1/sweeps"), {{"GET", list_sweeps}, {"POST", submit_sweep}}},
        {"/api/v1/sweeps/{id}", std::regex("/api/v1/sweeps/([^/]+)"), {{"GET", get_sweep}}},
        {"/api/v1/sweeps/{id}/cancel", std::regex("/api/v1/sweeps/([^/]+)/cancel"), {{"POST", cancel_sweep}}},
        {"/api/v1/presets", std::regex("/api/v1/presets"), {{"GET", presets}}},
        {"/api/v1/me", std::regex("/api/v1/me"), {{"GET", me}}},
        {"/api/v1/health", std::regex("/api/v1/health"), {{"GET", health}}, true},
        {"/api/v1/metrics", std::regex("/api/v1/metrics"), {{"GET", metrics}}},
        {"/metrics", std::regex("/metrics"), {{"GET", metrics}}},
        {"/api/v1/openapi.json", std::regex("/api/v1/openapi\\.json"), {{"GET", openapi}}, true},
    };
  }();
  return all;
}

std::vector<HttpApi::RouteInfo> HttpApi::route_table() {
  std::vector<RouteInfo> out;
  for (const Impl::Route& r : Impl::routes()) {
    RouteInfo& info = out.emplace_back(RouteInfo{r.pattern, {}});
    for (const auto& [method, handler] : r.methods) info.methods.push_back(method);
  }
  return out;
}

void HttpApi::install(httplib::Server& server) {
  HttpApi& api = *this;
  // A request without Content-Length or Transfer-Encoding has no body (RFC 9112 §6.3), but
  // httplib 0.11 would wait for one until its read timeout: such requests, and every GET,
  // are answered here, before httplib reads anything.
  server.set_pre_routing_handler([&api](const Request& req, Response& res) {
    t_request_start = Clock::now();
    t_request_timed = true;
    const bool has_body = req.has_header("Transfer-Encoding") ||
                          (req.has_header("Content-Length") && req.get_header_value("Content-Length") != "0");
    if (has_body && req.method != "GET" && req.method != "HEAD") return httplib::Server::HandlerResponse::Unhandled;
    Impl::dispatch(api, req, res);
    return httplib::Server::HandlerResponse::Handled;
  });
  // Requests with a body arrive here once httplib has read it (within max_body_bytes).
  const auto with_body = [&api](const Request& req, Response& res) { Impl::dispatch(api, req, res); };
  server.Post(".*", with_body);
  server.Put(".*", with_body);
  server.Patch(".*", with_body);
  server.Delete(".*", with_body);
  server.Options(".*", with_body);

  server.set_payload_max_length(options_.limits.max_body_bytes);
  // On every answer, the dashboard's too: no MIME sniffing, no framing, no referrer, and
  // scripts, styles and fetches from this origin only (images also from blob: URLs: the
  // dashboard shows pictures it fetched with its token).
  server.set_default_headers({
      {"X-Content-Type-Options", "nosniff"},
      {"X-Frame-Options", "DENY"},
      {"Referrer-Policy", "no-referrer"},
      {"Content-Security-Policy",
       "default-src 'self'; img-src 'self' blob:; frame-ancestors 'none'; base-uri 'none'; form-action 'self'"},
  });
  // httplib's own refusals (a body over the limit, a request it cannot parse) get the
  // JSON error body too.
  const std::size_t max_body = options_.limits.max_body_bytes;
  server.set_error_handler(httplib::Server::HandlerWithResponse([max_body](const Request& req, Response& res) {
    if (!res.body.empty() || res.is_chunked_content_provider_) return httplib::Server::HandlerResponse::Unhandled;
    if (res.status == 413) {
      send_error(res, ApiError(400, "the body is larger than max_body_bytes = " + std::to_string(max_body) + " bytes")
                          .with_limit("max_body_bytes", max_body));
    } else if (res.status == 404) {
      send_error(res, 404, "no route " + req.method + " " + req.path + "; the API is under /api/v1 (docs/api.md)");
    } else {
      send_error(res, res.status, "the request was refused (HTTP " + std::to_string(res.status) + "): malformed or unsupported");
    }
    return httplib::Server::HandlerResponse::Handled;
  }));
  server.set_exception_handler([](const Request&, Response& res, std::exception_ptr ep) {
    std::string what = "unknown";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    send_error(res, 500, "internal error: " + what);
  });
  server.set_logger([this](const Request& req, const Response& res) {
    const double seconds = t_request_timed ? std::chrono::duration<double>(Clock::now() - t_request_start).count() : 0;
    t_request_timed = false;
    metrics_.observe(req.method, Impl::route_label(req, res), res.status, seconds);
  });
}

}  // namespace magalign
