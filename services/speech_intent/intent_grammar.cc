#include "services/speech_intent/intent_grammar.h"

#include <algorithm>
#include <cctype>
#include <functional>
#include <map>
#include <set>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"

namespace rackscan::speech {

// ---------------------------------------------------------------------------------------------------------
// The command language. Keep every word in the PocketSphinx en-us dictionary (the recognizer checks).
// ---------------------------------------------------------------------------------------------------------
const IntentDefinitions& DefaultIntentDefinitions() {
  static const IntentDefinitions* const kDefinitions = [] {
    auto* d = new IntentDefinitions;
    d->rules = {
        {"please", "", {{"please", ""}}},
        {"unit", "", {{"metre | metres | meter | meters", ""}}},
        {"move_verb", "", {{"move | go | drive | turn | head", ""}}},
        {"direction",
         std::string(kSlotDirection),
         {{"forward | forwards | ahead | straight [ahead]", "forward"},
          {"back | backward | backwards | reverse", "backward"},
          {"left", "left"},
          {"right", "right"}}},
        {"amount",
         std::string(kSlotAmount),
         {{"a little [bit] | a bit | slightly | a tiny bit", "little"}, {"a lot | far | a long way", "lot"}}},
        {"metres",
         std::string(kSlotMetres),
         {{"half a <unit>", "0.5"},
          {"one <unit>", "1"},
          {"one and a half <unit>", "1.5"},
          {"two <unit>", "2"},
          {"three <unit>", "3"},
          {"four <unit>", "4"},
          {"five <unit>", "5"},
          {"six <unit>", "6"},
          {"seven <unit>", "7"},
          {"eight <unit>", "8"},
          {"nine <unit>", "9"},
          {"ten <unit>", "10"}}},
        {"zone",
         std::string(kSlotZone),
         {{"one", "1"},
          {"two", "2"},
          {"three", "3"},
          {"four", "4"},
          {"five", "5"},
          {"six", "6"},
          {"seven", "7"},
          {"eight", "8"},
          {"nine", "9"},
          {"alpha", "A"},
          {"bravo", "B"},
          {"charlie", "C"},
          {"delta", "D"},
          {"echo", "E"},
          {"foxtrot", "F"}}},
        {"in_zone", "", {{"[in] zone <zone>", ""}}},
    };
    d->intents = {
        // STOP first: when a text could be read two ways, stopping wins.
        {IntentType::kStop,
         {"[<please>] (stop | halt | freeze) [<please>]", "emergency stop", "stop (now | moving | right now)",
          "stop the (robot | forklift | vehicle | truck)"},
         {}},
        {IntentType::kStopCount,
         {"[<please>] (stop | end | finish) (counting | [the] (count | inventory | counting session))"},
         {}},
        {IntentType::kStartCount,
         {"[<please>] (start | begin) (counting | [a | the] [new] (count | inventory)) [<in_zone>]",
          "[<please>] count [the] boxes [<in_zone>]", "count <in_zone>"},
         {}},
        {IntentType::kExplore,
         {"[<please>] [start | go] (explore | exploring) [the (warehouse | area)]",
          "[<please>] explore the warehouse autonomously", "autonomous exploration"},
         {}},
        {IntentType::kMove,
         {"[<please>] [<move_verb>] [to the] <direction> [<amount> | <metres>] [<please>]",
          "[<please>] [<move_verb>] <amount> [to the] <direction>",
          "[<please>] [<move_verb>] <metres> [to the] <direction>"},
         {{std::string(kSlotAmount), "normal", std::string(kSlotMetres)}}},
        {IntentType::kStatus,
         {"how many boxes [(have you | did you) (counted | count | found) | are there | so far]",
          "[what is the] status", "status report", "report [the] status", "what is the count"},
         {}},
        {IntentType::kCancel, {"cancel [that | it | the (command | last command)]", "never mind", "abort", "forget it"}, {}},
    };
    return d;
  }();
  return *kDefinitions;
}

// ---------------------------------------------------------------------------------------------------------
// Compiled grammar.
// ---------------------------------------------------------------------------------------------------------
namespace {

void FillDefaults(const std::vector<DefaultSlot>& defaults, Slots* slots) {
  for (const DefaultSlot& d : defaults) {
    if (slots->count(d.slot) == 0 && (d.unless_slot.empty() || slots->count(d.unless_slot) == 0)) {
      (*slots)[d.slot] = d.value;
    }
  }
}

// The JSGF rule of the grammar words that are no command alone (reserved like "command" and "wake").
constexpr char kLoneWordRule[] = "lone_word";

struct Node {
  enum class Kind { kWord, kSequence, kAlternatives, kOptional, kRule };
  Kind kind = Kind::kSequence;
  std::string word;  // kWord.
  int rule = -1;     // kRule: index into Impl::rules.
  std::vector<Node> children;
};

struct CompiledAlternative {
  Node node;
  std::string value;
};

struct CompiledRule {
  std::string name;
  std::string slot;
  std::vector<CompiledAlternative> alternatives;
};

struct CompiledIntent {
  IntentType type;
  std::vector<Node> phrases;
  std::vector<DefaultSlot> defaults;
};

// Recursive-descent parser for the expansion syntax. Rule references are resolved by name.
class ExpansionParser {
 public:
  ExpansionParser(absl::string_view text, const std::map<std::string, int>& rule_index)
      : text_(text), rule_index_(rule_index) {}

  absl::StatusOr<Node> Parse() {
    absl::StatusOr<Node> node = ParseAlternatives();
    if (!node.ok()) return node;
    SkipSpace();
    if (pos_ != text_.size()) return Error("unexpected character");
    return node;
  }

 private:
  absl::Status Error(absl::string_view what) const {
    return absl::InvalidArgumentError(
        absl::StrCat("intent grammar: ", what, " at position ", pos_, " in expansion '", text_, "'"));
  }
  void SkipSpace() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
  }
  absl::StatusOr<Node> ParseAlternatives() {
    Node alt;
    alt.kind = Node::Kind::kAlternatives;
    while (true) {
      absl::StatusOr<Node> seq = ParseSequence();
      if (!seq.ok()) return seq;
      if (seq->children.empty()) return Error("empty alternative");
      alt.children.push_back(std::move(*seq));
      SkipSpace();
      if (pos_ < text_.size() && text_[pos_] == '|') {
        ++pos_;
        continue;
      }
      break;
    }
    if (alt.children.size() == 1) return std::move(alt.children[0]);
    return alt;
  }
  absl::StatusOr<Node> ParseSequence() {
    Node seq;
    seq.kind = Node::Kind::kSequence;
    while (true) {
      SkipSpace();
      if (pos_ >= text_.size()) break;
      const char c = text_[pos_];
      if (c == '|' || c == ')' || c == ']') break;
      if (c == '(' || c == '[') {
        ++pos_;
        absl::StatusOr<Node> inner = ParseAlternatives();
        if (!inner.ok()) return inner;
        SkipSpace();
        const char close = c == '(' ? ')' : ']';
        if (pos_ >= text_.size() || text_[pos_] != close) return Error(absl::StrCat("missing '", std::string(1, close), "'"));
        ++pos_;
        if (c == '[') {
          Node opt;
          opt.kind = Node::Kind::kOptional;
          opt.children.push_back(std::move(*inner));
          seq.children.push_back(std::move(opt));
        } else {
          seq.children.push_back(std::move(*inner));
        }
      } else if (c == '<') {
        const size_t end = text_.find('>', pos_);
        if (end == absl::string_view::npos) return Error("missing '>'");
        const std::string name(text_.substr(pos_ + 1, end - pos_ - 1));
        auto it = rule_index_.find(name);
        if (it == rule_index_.end()) return Error(absl::StrCat("reference to undefined rule <", name, ">"));
        Node ref;
        ref.kind = Node::Kind::kRule;
        ref.rule = it->second;
        seq.children.push_back(std::move(ref));
        pos_ = end + 1;
      } else if (std::islower(static_cast<unsigned char>(c))) {
        const size_t start = pos_;
        while (pos_ < text_.size() && (std::islower(static_cast<unsigned char>(text_[pos_])) || text_[pos_] == '\'')) ++pos_;
        Node word;
        word.kind = Node::Kind::kWord;
        word.word = std::string(text_.substr(start, pos_ - start));
        seq.children.push_back(std::move(word));
      } else {
        return Error(absl::StrCat("unexpected character '", std::string(1, c), "' (words are lower-case letters)"));
      }
    }
    return seq;
  }

  absl::string_view text_;
  const std::map<std::string, int>& rule_index_;
  size_t pos_ = 0;
};

struct MatchState {
  size_t pos = 0;
  std::vector<std::pair<std::string, std::string>> slots;
};

void CollectWords(const Node& node, std::set<std::string>* words) {
  if (node.kind == Node::Kind::kWord) words->insert(node.word);
  for (const Node& c : node.children) CollectWords(c, words);
}

void CollectRefs(const Node& node, std::vector<int>* refs) {
  if (node.kind == Node::Kind::kRule) refs->push_back(node.rule);
  for (const Node& c : node.children) CollectRefs(c, refs);
}

const char* const kNumberWords[] = {"zero", "one", "two", "three", "four", "five",
                                    "six",  "seven", "eight", "nine", "ten"};
constexpr int kMaxSpelledNumber = 10;

bool IsUnitAbbreviation(absl::string_view w) { return w == "m" || w == "metre" || w == "meters" || w == "metres" || w == "meter"; }

}  // namespace

struct IntentGrammar::Impl {
  std::vector<CompiledRule> rules;
  std::vector<CompiledIntent> intents;

  void Match(const Node& node, const std::vector<std::string>& words, const MatchState& in,
             std::vector<MatchState>* out) const {
    switch (node.kind) {
      case Node::Kind::kWord:
        if (in.pos < words.size() && words[in.pos] == node.word) {
          MatchState s = in;
          ++s.pos;
          out->push_back(std::move(s));
        }
        return;
      case Node::Kind::kSequence: {
        std::vector<MatchState> states = {in};
        for (const Node& child : node.children) {
          std::vector<MatchState> next;
          for (const MatchState& s : states) Match(child, words, s, &next);
          states = std::move(next);
          if (states.empty()) return;
        }
        out->insert(out->end(), states.begin(), states.end());
        return;
      }
      case Node::Kind::kAlternatives:
        for (const Node& child : node.children) Match(child, words, in, out);
        return;
      case Node::Kind::kOptional:
        out->push_back(in);
        Match(node.children[0], words, in, out);
        return;
      case Node::Kind::kRule: {
        const CompiledRule& rule = rules[static_cast<size_t>(node.rule)];
        for (const CompiledAlternative& alt : rule.alternatives) {
          std::vector<MatchState> tmp;
          Match(alt.node, words, in, &tmp);
          for (MatchState& s : tmp) {
            if (!rule.slot.empty()) s.slots.emplace_back(rule.slot, alt.value);
            out->push_back(std::move(s));
          }
        }
        return;
      }
    }
  }

  std::string ToJsgfText(const Node& node, bool nested) const {
    switch (node.kind) {
      case Node::Kind::kWord:
        return node.word;
      case Node::Kind::kRule:
        return absl::StrCat("<", rules[static_cast<size_t>(node.rule)].name, ">");
      case Node::Kind::kOptional:
        return absl::StrCat("[ ", ToJsgfText(node.children[0], false), " ]");
      case Node::Kind::kSequence: {
        std::vector<std::string> parts;
        for (const Node& c : node.children) parts.push_back(ToJsgfText(c, true));
        return absl::StrJoin(parts, " ");
      }
      case Node::Kind::kAlternatives: {
        std::vector<std::string> parts;
        for (const Node& c : node.children) parts.push_back(ToJsgfText(c, false));
        const std::string joined = absl::StrJoin(parts, " | ");
        return nested ? absl::StrCat("( ", joined, " )") : joined;
      }
    }
    return "";
  }
};

IntentGrammar::IntentGrammar(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
IntentGrammar::~IntentGrammar() = default;

absl::StatusOr<std::unique_ptr<IntentGrammar>> IntentGrammar::Create(const IntentDefinitions& definitions) {
  auto impl = std::make_unique<Impl>();
  std::map<std::string, int> rule_index;
  for (const RuleDefinition& r : definitions.rules) {
    if (r.name.empty() || r.name == "command" || r.name == "wake" || r.name == kLoneWordRule ||
        absl::StartsWith(r.name, "intent_")) {
      return absl::InvalidArgumentError(absl::StrCat("intent grammar: rule name '", r.name, "' is empty or reserved"));
    }
    if (!rule_index.emplace(r.name, static_cast<int>(rule_index.size())).second) {
      return absl::InvalidArgumentError(absl::StrCat("intent grammar: rule <", r.name, "> is defined twice"));
    }
  }
  for (const RuleDefinition& r : definitions.rules) {
    CompiledRule rule{r.name, r.slot, {}};
    if (r.alternatives.empty()) {
      return absl::InvalidArgumentError(absl::StrCat("intent grammar: rule <", r.name, "> has no alternatives"));
    }
    for (const RuleAlternative& a : r.alternatives) {
      absl::StatusOr<Node> node = ExpansionParser(a.expansion, rule_index).Parse();
      if (!node.ok()) return node.status();
      if (!r.slot.empty() && a.value.empty()) {
        return absl::InvalidArgumentError(
            absl::StrCat("intent grammar: slot rule <", r.name, "> alternative '", a.expansion, "' has no value"));
      }
      rule.alternatives.push_back({std::move(*node), a.value});
    }
    impl->rules.push_back(std::move(rule));
  }
  // Recursion check: depth-first search over rule references.
  std::vector<int> state(impl->rules.size(), 0);  // 0 new, 1 on stack, 2 done.
  std::function<bool(int)> cyclic = [&](int r) {
    if (state[r] == 1) return true;
    if (state[r] == 2) return false;
    state[r] = 1;
    std::vector<int> refs;
    for (const CompiledAlternative& a : impl->rules[static_cast<size_t>(r)].alternatives) CollectRefs(a.node, &refs);
    for (int ref : refs) {
      if (cyclic(ref)) return true;
    }
    state[r] = 2;
    return false;
  };
  for (size_t r = 0; r < impl->rules.size(); ++r) {
    if (cyclic(static_cast<int>(r))) {
      return absl::InvalidArgumentError(absl::StrCat("intent grammar: rule <", impl->rules[r].name, "> is recursive"));
    }
  }
  std::set<IntentType> seen;
  for (const IntentDefinition& def : definitions.intents) {
    if (def.type == IntentType::kNone) return absl::InvalidArgumentError("intent grammar: NONE cannot have phrases");
    if (!seen.insert(def.type).second) {
      return absl::InvalidArgumentError(absl::StrCat("intent grammar: ", IntentTypeName(def.type), " is defined twice"));
    }
    if (def.phrases.empty()) {
      return absl::InvalidArgumentError(absl::StrCat("intent grammar: ", IntentTypeName(def.type), " has no phrases"));
    }
    CompiledIntent intent{def.type, {}, def.defaults};
    for (const std::string& phrase : def.phrases) {
      absl::StatusOr<Node> node = ExpansionParser(phrase, rule_index).Parse();
      if (!node.ok()) return node.status();
      intent.phrases.push_back(std::move(*node));
    }
    impl->intents.push_back(std::move(intent));
  }
  return std::unique_ptr<IntentGrammar>(new IntentGrammar(std::move(impl)));
}

std::vector<std::string> IntentGrammar::NormalizeWords(absl::string_view text) {
  std::string cleaned;
  cleaned.reserve(text.size());
  for (char c : text) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (std::isalnum(u) || c == '.') {
      cleaned.push_back(static_cast<char>(std::tolower(u)));
    } else if (c == '\'') {
      // "what's" -> "whats": apostrophes never separate words.
    } else {
      cleaned.push_back(' ');
    }
  }
  std::vector<std::string> raw = absl::StrSplit(cleaned, ' ', absl::SkipEmpty());
  std::vector<std::string> words;
  for (size_t i = 0; i < raw.size(); ++i) {
    std::string w = raw[i];
    while (!w.empty() && w.back() == '.') w.pop_back();  // Sentence-final full stop.
    while (!w.empty() && w.front() == '.' && (w.size() < 2 || !std::isdigit(static_cast<unsigned char>(w[1])))) w.erase(0, 1);
    if (w.empty()) continue;
    // Split "2m" into "2" "m".
    std::string unit;
    if (w.size() > 1 && w.back() == 'm' && std::isdigit(static_cast<unsigned char>(w[w.size() - 2]))) {
      unit = "m";
      w.pop_back();
    }
    const bool numeric = std::all_of(w.begin(), w.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)) || c == '.'; });
    if (numeric) {
      if (w == "1.5") {
        words.insert(words.end(), {"one", "and", "a", "half"});
      } else if (w == "0.5" || w == ".5") {
        words.insert(words.end(), {"half", "a"});
      } else if (w.find('.') == std::string::npos && w.size() <= 2 && std::stoi(w) <= kMaxSpelledNumber) {
        words.push_back(kNumberWords[std::stoi(w)]);
      } else {
        words.push_back(w);
      }
      std::string next = i + 1 < raw.size() ? raw[i + 1] : std::string();
      while (!next.empty() && next.back() == '.') next.pop_back();  // "3 m." ends a sentence
      const bool next_is_unit = unit.empty() && IsUnitAbbreviation(next);
      if (!unit.empty() || next_is_unit) {
        const bool singular = w == "1" || w == "0.5" || w == ".5";
        words.push_back(singular ? "metre" : "metres");
        if (next_is_unit) ++i;
      }
      continue;
    }
    // Typed text only (the recogniser's words are the grammar's): "what's" and a zone given by its letter.
    if (w == "whats") {
      words.insert(words.end(), {"what", "is"});
      continue;
    }
    if (w.size() == 1 && w[0] >= 'a' && w[0] <= 'f' && !words.empty() && words.back() == "zone") {
      static constexpr const char* kZoneWords[] = {"alpha", "bravo", "charlie", "delta", "echo", "foxtrot"};
      words.push_back(kZoneWords[w[0] - 'a']);
      continue;
    }
    words.push_back(w);
  }
  return words;
}

Intent IntentGrammar::ParseText(absl::string_view text) const {
  const std::vector<std::string> words = NormalizeWords(text);
  Intent result;
  result.transcript = absl::StrJoin(words, " ");
  if (words.empty()) return result;
  for (const CompiledIntent& intent : impl_->intents) {
    for (const Node& phrase : intent.phrases) {
      std::vector<MatchState> states;
      impl_->Match(phrase, words, MatchState{}, &states);
      for (const MatchState& s : states) {
        if (s.pos != words.size()) continue;
        result.type = intent.type;
        result.confidence = 1.0;
        for (const auto& [slot, value] : s.slots) result.slots[slot] = value;
        FillDefaults(intent.defaults, &result.slots);
        return result;
      }
    }
  }
  return result;
}

void AddDefaultSlots(const IntentDefinitions& definitions, IntentType type, Slots* slots) {
  for (const IntentDefinition& intent : definitions.intents) {
    if (intent.type == type) FillDefaults(intent.defaults, slots);
  }
}

std::string IntentGrammar::ToJsgf(absl::string_view wake_phrase, LoneWords lone_words_rule,
                                  absl::string_view grammar_name) const {
  std::string out = absl::StrCat("#JSGF V1.0;\n\ngrammar ", grammar_name, ";\n\n");
  std::vector<std::string> intent_refs;
  for (const CompiledIntent& intent : impl_->intents) {
    const std::string name = absl::StrCat("intent_", absl::AsciiStrToLower(IntentTypeName(intent.type)));
    intent_refs.push_back(absl::StrCat("<", name, ">"));
    std::vector<std::string> phrases;
    for (const Node& p : intent.phrases) phrases.push_back(impl_->ToJsgfText(p, true));
    absl::StrAppend(&out, "<", name, "> = ", absl::StrJoin(phrases, " | "), ";\n");
  }
  for (const CompiledRule& rule : impl_->rules) {
    std::vector<std::string> alts;
    for (const CompiledAlternative& a : rule.alternatives) alts.push_back(impl_->ToJsgfText(a.node, true));
    absl::StrAppend(&out, "<", rule.name, "> = ", absl::StrJoin(alts, " | "), ";\n");
  }
  std::vector<std::string> lone_words;
  if (lone_words_rule == LoneWords::kAsThemselves) {
    for (const std::string& word : Vocabulary()) {
      if (ParseText(word).type == IntentType::kNone) lone_words.push_back(word);
    }
  }
  if (!lone_words.empty()) {
    absl::StrAppend(&out, "<", kLoneWordRule, "> = ", absl::StrJoin(lone_words, " | "), ";\n");
    intent_refs.push_back(absl::StrCat("<", kLoneWordRule, ">"));
  }
  const std::vector<std::string> wake = NormalizeWords(wake_phrase);
  if (wake.empty()) {
    absl::StrAppend(&out, "\npublic <command> = ", absl::StrJoin(intent_refs, " | "), ";\n");
  } else {
    absl::StrAppend(&out, "<wake> = ", absl::StrJoin(wake, " "), ";\n");
    absl::StrAppend(&out, "\npublic <command> = <wake> ( ", absl::StrJoin(intent_refs, " | "), " );\n");
  }
  return out;
}

std::vector<std::string> IntentGrammar::Vocabulary() const {
  std::set<std::string> words;
  for (const CompiledRule& r : impl_->rules) {
    for (const CompiledAlternative& a : r.alternatives) CollectWords(a.node, &words);
  }
  for (const CompiledIntent& i : impl_->intents) {
    for (const Node& p : i.phrases) CollectWords(p, &words);
  }
  return std::vector<std::string>(words.begin(), words.end());
}

}  // namespace rackscan::speech
