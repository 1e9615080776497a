// The builtin and openai providers.

#include "server/agent/provider.hpp"

#include "server/agent/http_client.hpp"
#include "server/agent/log.hpp"
#include "skills/feedback.hpp"
#include "skills/interpreter.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

namespace sf::server {

using nlohmann::json;

namespace {

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot read the prompt file");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void replaceAll(std::string& s, const std::string& from, const std::string& to) {
  for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
}

// ---------------------------------------------------------------- builtin

class BuiltinProvider final : public Provider {
 public:
  std::string name() const override { return "builtin"; }
  ChatOutcome chat(const std::string& text, const ChatContext& ctx) override {
    const skills::Interpretation in = skills::interpret(text, *ctx.world, ctx.vehicle, ctx.limits);
    ChatOutcome out;
    out.reply = in.reply;
    out.script = in.script;
    out.stop = in.stop;
    return out;
  }
};

// ---------------------------------------------------------------- openai

std::string skillsText() {
  std::string out;
  for (const auto& s : skills::skillLibrary()) {
    out += "- " + s.name + ": " + s.description;
    if (s.fields.empty()) {
      out += " No arguments.\n";
      continue;
    }
    out += " Arguments:\n";
    for (const auto& f : s.fields) {
      out += "  - " + f.name + " (";
      switch (f.type) {
        case skills::FieldType::kNumber:
          out += "number";
          break;
        case skills::FieldType::kInteger:
          out += "integer";
          break;
        case skills::FieldType::kString:
          out += "string";
          break;
        case skills::FieldType::kWaypoints:
          out += "list of {x_m, y_m, z_m?} or {landmark}";
          break;
      }
      out += f.required ? ", required" : ", optional";
      if (f.min && f.max)
        out += ", " + fmt(*f.min) + " to " + fmt(*f.max);
      else if (f.min)
        out += ", at least " + fmt(*f.min);
      else if (f.max)
        out += ", at most " + fmt(*f.max);
      if (f.fallback) out += ", default " + fmt(*f.fallback);
      if (f.text_fallback) out += ", default \"" + *f.text_fallback + "\"";
      if (!f.choices.empty()) {
        out += ", one of";
        for (std::size_t i = 0; i < f.choices.size(); ++i) out += (i ? ", " : " ") + f.choices[i];
      }
      out += "): " + f.description + "\n";
    }
  }
  return out;
}

std::string landmarksText(const skills::WorldInfo& w) {
  if (w.landmarks.empty()) return "(none)\n";
  std::string out;
  for (const auto& l : w.landmarks)
    out += "- " + l.name + " at " + skills::pointText(l.position_m) +
           (l.description.empty() ? "" : ": " + l.description) + "\n";
  return out;
}

std::string geofenceText(const skills::WorldInfo& w) {
  const auto& g = w.geofence;
  return "x " + fmt(g.min.x()) + " to " + fmt(g.max.x()) + " m, y " + fmt(g.min.y()) + " to " +
         fmt(g.max.y()) + " m, z " + fmt(g.min.z()) + " to " + fmt(g.max.z()) +
         " m. Targets must lie at least " + fmt(w.geofence_margin_m) +
         " m inside it; flying altitude " + fmt(w.min_altitude_m) + " to " + fmt(w.maxAltitude()) +
         " m; speed at most " + fmt(w.max_speed_mps) + " m/s.";
}

std::string limitsText(const skills::ScriptLimits& l) {
  return "At most " + std::to_string(l.max_steps) +
         " steps after expanding repeat blocks; a repeat count at most " +
         std::to_string(l.max_repeat) + "; repeat blocks nested at most " +
         std::to_string(l.max_depth) + " deep; the whole script at most " + fmt(l.max_duration_s) +
         " s of flight.";
}

/// The text inside a ```json fence, else the text.
std::string jsonPart(const std::string& text) {
  const std::size_t open = text.find("```");
  if (open == std::string::npos) return text;
  const std::size_t start = text.find('\n', open);
  const std::size_t close = text.find("```", open + 3);
  if (start == std::string::npos || close == std::string::npos || close < start) return text;
  return text.substr(start + 1, close - start - 1);
}

bool looksLikeJson(const std::string& text) {
  const std::string t = jsonPart(text);
  const std::size_t i = t.find_first_not_of(" \t\r\n");
  return i != std::string::npos && t[i] == '{';
}

std::string scrub(std::string s, const std::string& secret) {
  if (secret.size() >= 4) replaceAll(s, secret, "***");
  return s;
}

class OpenAiProvider final : public Provider {
 public:
  explicit OpenAiProvider(const LlmConfig& c) : c_(c), prompts_(loadPrompts(c.prompts_dir)) {
    url_ = c_.base_url;
    while (!url_.empty() && url_.back() == '/') url_.pop_back();
    url_ += "/chat/completions";
  }
  std::string name() const override { return "openai"; }

  ChatOutcome chat(const std::string& text, const ChatContext& ctx) override {
    ChatOutcome out;
    json messages = json::array();
    messages.push_back({{"role", "system"}, {"content", renderSystemPrompt(prompts_, ctx)}});
    addExamples(messages);
    messages.push_back({{"role", "user"}, {"content", text}});
    for (int round = 0;; ++round) {
      const ModelAnswer a = request(messages, out.attempts);
      if (a.tool_name && *a.tool_name == "stop_mission") {
        out.stop = true;
        out.reply = a.text.empty() ? "Stopping." : a.text;
        return out;
      }
      std::optional<std::string> script_text;
      std::string reply = a.text;
      std::vector<skills::Problem> problems;
      json script;
      if (a.tool_name && *a.tool_name != "run_script") {
        problems.push_back({"", "there is no tool named \"" + *a.tool_name +
                                    "\"; the tools are run_script and stop_mission"});
      } else if (a.arguments) {
        script_text = a.arguments;
      } else if (c_.mode == "json" || looksLikeJson(a.text)) {
        // The whole answer is {"reply", "script", "stop"} (json mode, or a model
        // that wrote its call as text).
        script_text = jsonPart(a.text);
      }
      if (script_text) {
        json args;
        try {
          args = json::parse(*script_text);
        } catch (const json::exception& e) {
          problems.push_back({"", std::string("the arguments are not valid JSON: ") + e.what()});
        }
        if (problems.empty()) {
          if (!args.is_object()) {
            problems.push_back({"", "the answer must be a JSON object"});
          } else if (args.contains("steps")) {
            script = args;  // the script itself
          } else {
            if (args.contains("reply") && args["reply"].is_string())
              reply = args["reply"].get<std::string>();
            if (args.value("stop", false) == true) {
              out.stop = true;
              out.reply = reply.empty() ? "Stopping." : reply;
              return out;
            }
            if (args.contains("script") && !args["script"].is_null()) script = args["script"];
          }
        }
      }
      if (problems.empty() && script.is_null()) {
        // A plain answer: nothing to fly.
        out.reply = reply.empty() ? "I have nothing to do for that." : reply;
        return out;
      }
      if (problems.empty()) {
        const auto v = skills::validateScript(script, *ctx.world, ctx.vehicle, ctx.limits);
        if (v.ok()) {
          out.script = script;
          out.reply = reply.empty() ? stepsText(v.steps, *ctx.world) : reply;
          return out;
        }
        problems = v.problems;
      }
      if (round >= c_.max_repairs) {
        out.problems = problems;
        out.reply = "I could not make a valid plan for that (" + std::to_string(problems.size()) +
                    " problem" + (problems.size() == 1 ? "" : "s") +
                    ", first: " + (problems[0].path.empty() ? "" : problems[0].path + ": ") +
                    problems[0].message + "). Nothing moved.";
        return out;
      }
      ++out.repairs;
      log("llm: the model's script is invalid (" + std::to_string(problems.size()) +
          " problems); repair round " + std::to_string(out.repairs));
      messages.push_back(a.message);
      const std::string feedback =
          "The executor refused the script; nothing moved. Problems:\n" +
          skills::toString(problems) +
          "Fix them and answer again, or explain in text why it cannot be done.";
      if (a.tool_call_id)
        messages.push_back(
            {{"role", "tool"}, {"tool_call_id", *a.tool_call_id}, {"content", feedback}});
      else
        messages.push_back({{"role", "user"}, {"content", feedback}});
    }
  }

 private:
  static std::string stepsText(const std::vector<skills::Step>& steps,
                               const skills::WorldInfo& world) {
    std::string out;
    for (std::size_t i = 0; i < steps.size() && i < 6; ++i) {
      std::string t = skills::stepStartText(steps[i], world);
      if (!t.empty() && t.back() == '.') t.pop_back();
      if (i) {
        t[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(t[0])));
        out += ", then ";
      }
      out += t;
    }
    if (steps.size() > 6) out += ", and more";
    return out + ".";
  }

  void addExamples(json& messages) const {
    int k = 0;
    for (const auto& ex : prompts_.examples) {
      messages.push_back({{"role", "user"}, {"content", ex.at("user")}});
      const std::string reply = ex.value("reply", "");
      if (!ex.contains("script")) {
        messages.push_back({{"role", "assistant"}, {"content", reply}});
        continue;
      }
      if (c_.mode == "json") {
        messages.push_back(
            {{"role", "assistant"},
             {"content",
              json{{"reply", reply}, {"script", ex["script"]}, {"stop", false}}.dump()}});
        continue;
      }
      const std::string id = "example_" + std::to_string(++k);
      messages.push_back(
          {{"role", "assistant"},
           {"content", nullptr},
           {"tool_calls",
            json::array(
                {{{"id", id},
                  {"type", "function"},
                  {"function",
                   {{"name", "run_script"},
                    {"arguments", json{{"reply", reply}, {"script", ex["script"]}}.dump()}}}}})}});
      messages.push_back({{"role", "tool"}, {"tool_call_id", id}, {"content", "accepted"}});
    }
  }

  json body(const json& messages) const {
    json b = {{"model", c_.model}, {"messages", messages}, {"temperature", c_.temperature}};
    if (c_.mode == "json") {
      b["response_format"] = {{"type", "json_object"}};
      return b;
    }
    json params = {{"type", "object"},
                   {"properties",
                    {{"reply", {{"type", "string"}, {"description", "one sentence for the user"}}},
                     {"script", skills::scriptSchema(nullptr)}}},
                   {"required", {"reply", "script"}},
                   {"additionalProperties", false}};
    b["tools"] =
        json::array({{{"type", "function"},
                      {"function",
                       {{"name", "run_script"},
                        {"description", "Validate and run a skill script on the drone."},
                        {"parameters", params}}}},
                     {{"type", "function"},
                      {"function",
                       {{"name", "stop_mission"},
                        {"description", "Stop the current mission: brake and hover."},
                        {"parameters", {{"type", "object"}, {"properties", json::object()}}}}}}});
    b["tool_choice"] = "auto";
    return b;
  }

  /// One answer of the model, with retries on timeouts, connection errors,
  /// 429 and 5xx.
  ModelAnswer request(const json& messages, int& attempts) {
    const std::string payload = body(messages).dump();
    std::vector<std::string> headers;
    if (!c_.api_key.empty()) headers.push_back("Authorization: Bearer " + c_.api_key);
    std::string last;
    for (int k = 0; k <= c_.retries; ++k) {
      if (k > 0) {
        const double wait = c_.backoff_s * std::pow(2.0, k - 1);
        std::this_thread::sleep_for(std::chrono::duration<double>(wait));
      }
      ++attempts;
      const HttpResult r = httpPostJson(url_, payload, headers, c_.timeout_s, c_.connect_timeout_s);
      if (r.status == 200) return parseCompletion(r.body);
      if (r.status == 0) {
        last = r.timed_out ? "no answer within " + fmt(c_.timeout_s) + " s"
                           : scrub(r.error, c_.api_key);
      } else {
        last = "HTTP " + std::to_string(r.status) + upstreamMessage(r.body);
        if (r.status != 429 && r.status < 500) break;  // retrying will not help
      }
      log("llm: attempt " + std::to_string(k + 1) + " failed: " + last);
    }
    throw ProviderError("the language model (" + c_.base_url + ") is unavailable: " + last +
                        " after " + std::to_string(attempts) + " attempt" +
                        (attempts == 1 ? "" : "s") + ". Nothing moved.");
  }

  std::string upstreamMessage(const std::string& body) const {
    try {
      const json j = json::parse(body);
      if (j.contains("error") && j["error"].is_object() && j["error"].contains("message") &&
          j["error"]["message"].is_string()) {
        std::string m = scrub(j["error"]["message"].get<std::string>(), c_.api_key);
        if (m.size() > 200) m.replace(200, std::string::npos, "...");
        return " (" + m + ")";
      }
    } catch (const json::exception&) {
    }
    return "";
  }

  LlmConfig c_;
  Prompts prompts_;
  std::string url_;
};

}  // namespace

Prompts loadPrompts(const std::string& dir) {
  Prompts p;
  p.system_template = readText(dir + "/system.md");
  for (const char* key :
       {"{{skills}}", "{{landmarks}}", "{{geofence}}", "{{vehicle}}", "{{limits}}"})
    if (p.system_template.find(key) == std::string::npos)
      throw ConfigError(dir + "/system.md: the placeholder " + std::string(key) + " is missing");
  const std::string path = dir + "/examples.json";
  try {
    p.examples = json::parse(readText(path));
  } catch (const json::exception& e) {
    throw ConfigError(path + ": not valid JSON: " + e.what());
  }
  if (!p.examples.is_array()) throw ConfigError(path + ": must be an array of examples");
  for (std::size_t i = 0; i < p.examples.size(); ++i) {
    const json& ex = p.examples[i];
    const std::string at = path + ": /" + std::to_string(i);
    if (!ex.is_object() || !ex.contains("user") || !ex["user"].is_string())
      throw ConfigError(at + ": each example needs a \"user\" text");
    if (ex.contains("script") && !ex["script"].is_object())
      throw ConfigError(at + "/script: must be a script object");
  }
  return p;
}

std::string renderSystemPrompt(const Prompts& prompts, const ChatContext& ctx) {
  std::string s = prompts.system_template;
  replaceAll(s, "{{skills}}", skillsText());
  replaceAll(s, "{{landmarks}}", landmarksText(*ctx.world));
  replaceAll(s, "{{geofence}}", geofenceText(*ctx.world));
  replaceAll(s, "{{vehicle}}", ctx.vehicle_text);
  replaceAll(s, "{{limits}}", limitsText(ctx.limits));
  return s;
}

ModelAnswer parseCompletion(const std::string& body) {
  json j;
  try {
    j = json::parse(body);
  } catch (const json::exception&) {
    throw ProviderError("the language model's answer is not JSON. Nothing moved.");
  }
  if (!j.is_object() || !j.contains("choices") || !j["choices"].is_array() ||
      j["choices"].empty() || !j["choices"][0].is_object() ||
      !j["choices"][0].contains("message") || !j["choices"][0]["message"].is_object())
    throw ProviderError("the language model's answer is not a chat completion. Nothing moved.");
  ModelAnswer a;
  a.message = j["choices"][0]["message"];
  if (!a.message.contains("role")) a.message["role"] = "assistant";
  if (a.message.contains("content") && a.message["content"].is_string())
    a.text = a.message["content"].get<std::string>();
  if (a.message.contains("tool_calls") && a.message["tool_calls"].is_array() &&
      !a.message["tool_calls"].empty()) {
    const json& call = a.message["tool_calls"][0];
    if (call.is_object()) {
      if (call.contains("id") && call["id"].is_string())
        a.tool_call_id = call["id"].get<std::string>();
      if (call.contains("function") && call["function"].is_object()) {
        const json& f = call["function"];
        if (f.contains("name") && f["name"].is_string()) a.tool_name = f["name"].get<std::string>();
        if (f.contains("arguments")) {
          a.arguments = f["arguments"].is_string() ? f["arguments"].get<std::string>()
                                                   : f["arguments"].dump();
        }
      }
    }
    // Only the first call is used; the others would be answered without a result.
    if (a.message["tool_calls"].size() > 1)
      a.message["tool_calls"] = json::array({a.message["tool_calls"][0]});
  }
  return a;
}

std::unique_ptr<Provider> makeBuiltinProvider() {
  return std::make_unique<BuiltinProvider>();
}

std::unique_ptr<Provider> makeOpenAiProvider(const LlmConfig& config) {
  return std::make_unique<OpenAiProvider>(config);
}

std::unique_ptr<Provider> makeProvider(const LlmConfig& config) {
  if (config.provider == "openai") return makeOpenAiProvider(config);
  if (config.provider == "builtin") return makeBuiltinProvider();
  throw ConfigError("unknown LLM provider \"" + config.provider + "\" (builtin or openai)");
}

}  // namespace sf::server
