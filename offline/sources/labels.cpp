#include "offline/sources/labels.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <set>

#include "common/error.h"
#include "common/files.h"
#include "common/json_file.h"

namespace protofind {

std::vector<std::string> Tokenize(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  for (unsigned char c : text) {
    // Bytes >= 0x80 (UTF-8) count as letters so that "sauté" stays one word.
    if (std::isalnum(c) || c >= 0x80) {
      cur.push_back(char(std::tolower(c)));
    } else if (!cur.empty()) {
      out.push_back(cur);
      cur.clear();
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

std::string Singular(const std::string& w) {
  auto ends = [&](const char* suffix) {
    const std::size_t n = std::char_traits<char>::length(suffix);
    return w.size() > n && w.compare(w.size() - n, n, suffix) == 0;
  };
  if (w.size() <= 3) return w;
  if (ends("sses") || ends("shes") || ends("ches") || ends("xes")) return w.substr(0, w.size() - 2);
  if (ends("ies") && w.size() > 4) return w.substr(0, w.size() - 3) + "y";
  if (ends("ss") || ends("us") || ends("is")) return w;
  if (ends("s")) return w.substr(0, w.size() - 1);
  return w;
}

std::vector<std::string> MatchTokens(const std::string& text) {
  auto t = Tokenize(text);
  for (auto& w : t) w = Singular(w);
  return t;
}

std::string JoinTokens(const std::vector<std::string>& tokens) {
  std::string s;
  for (const auto& t : tokens) s += (s.empty() ? "" : " ") + t;
  return s;
}

namespace {

// Position of `phrase` as a contiguous run of whole words in `tokens`, or npos.
std::size_t FindPhrase(const std::vector<std::string>& tokens, const std::vector<std::string>& phrase) {
  if (phrase.empty() || phrase.size() > tokens.size()) return std::string::npos;
  for (std::size_t i = 0; i + phrase.size() <= tokens.size(); ++i) {
    if (std::equal(phrase.begin(), phrase.end(), tokens.begin() + std::ptrdiff_t(i))) return i;
  }
  return std::string::npos;
}

}  // namespace

bool ContainsPhrase(const std::vector<std::string>& tokens, const std::vector<std::string>& phrase) {
  return FindPhrase(tokens, phrase) != std::string::npos;
}

LabelSet LabelSet::Default() { return FromFile(ShippedDataFile("labels.json")); }

LabelSet LabelSet::FromFile(const std::filesystem::path& path) {
  const std::string name = path.string();
  const nlohmann::json doc = ReadJsonFile(path, "protofind-labels");
  if (!doc.contains("labels") || !doc["labels"].is_object()) {
    throw InputError(name + ": \"labels\" must be an object of label -> {synonyms, parent}");
  }
  LabelSet set;
  for (const auto& [key, value] : doc["labels"].items()) {
    Label l;
    l.name = JoinTokens(Tokenize(key));
    if (l.name.empty()) throw InputError(name + ": label '" + key + "' has no words");
    if (!value.is_object()) throw InputError(name + ": label '" + key + "' must be an object");
    if (value.contains("synonyms")) {
      if (!value["synonyms"].is_array()) {
        throw InputError(name + ": label '" + key + "': \"synonyms\" must be a list of strings");
      }
      for (const auto& s : value["synonyms"]) {
        if (!s.is_string()) throw InputError(name + ": label '" + key + "': a synonym is not a string");
        const std::string syn = JoinTokens(Tokenize(s.get<std::string>()));
        if (!syn.empty()) l.synonyms.push_back(syn);
      }
    }
    if (value.contains("parent")) {
      if (!value["parent"].is_string()) throw InputError(name + ": label '" + key + "': \"parent\" must be a string");
      l.parent = JoinTokens(Tokenize(value["parent"].get<std::string>()));
    }
    set.labels_[l.name] = l;
  }
  for (const auto& [n, l] : set.labels_) {
    if (!l.parent.empty() && !set.labels_.count(l.parent)) {
      throw InputError(name + ": label '" + n + "' names parent '" + l.parent + "', which is not a label");
    }
  }
  // A cycle would make Ancestors loop.
  for (const auto& [n, l] : set.labels_) {
    std::set<std::string> seen{n};
    for (std::string p = l.parent; !p.empty(); p = set.labels_.at(p).parent) {
      if (!seen.insert(p).second) throw InputError(name + ": label '" + n + "' is its own ancestor");
    }
  }
  return set;
}

void LabelSet::Merge(const LabelSet& other) {
  for (const auto& [n, l] : other.labels_) {
    auto& mine = labels_[n];
    mine.name = n;
    for (const auto& s : l.synonyms) {
      if (std::find(mine.synonyms.begin(), mine.synonyms.end(), s) == mine.synonyms.end()) mine.synonyms.push_back(s);
    }
    if (!l.parent.empty()) mine.parent = l.parent;
  }
}

bool LabelSet::Match(const std::vector<std::string>& q, std::string* label, std::string* phrase) const {
  std::size_t best = 0;
  for (const auto& [n, l] : labels_) {
    std::vector<std::string> candidates = {n};
    candidates.insert(candidates.end(), l.synonyms.begin(), l.synonyms.end());
    for (const auto& c : candidates) {
      const auto words = MatchTokens(c);
      // Longest phrase wins; among equals, the label's own name before a synonym, then by name.
      if (words.size() > best && FindPhrase(q, words) != std::string::npos) {
        best = words.size();
        *label = n;
        *phrase = c;
      }
    }
  }
  return best > 0;
}

std::string LabelSet::Resolve(const std::string& query) const {
  std::string label, phrase;
  return Match(MatchTokens(query), &label, &phrase) ? label : std::string();
}

std::vector<std::string> LabelSet::SearchPhrases(const std::string& query) const {
  const auto q = MatchTokens(query);
  std::string label, phrase;
  if (!Match(q, &label, &phrase)) return {JoinTokens(q)};
  std::vector<std::string> out;
  auto add = [&](const std::string& p) {
    if (std::find(out.begin(), out.end(), p) == out.end()) out.push_back(p);
  };
  // The label, its synonyms, then everything below it, breadth first.
  std::vector<std::string> frontier = {label};
  while (!frontier.empty()) {
    std::vector<std::string> next;
    for (const auto& f : frontier) {
      const Label& l = labels_.at(f);
      add(l.name);
      for (const auto& s : l.synonyms) add(s);
      for (const auto& [n, child] : labels_) {
        if (child.parent == f) next.push_back(n);
      }
    }
    frontier = next;
  }
  return out;
}

std::vector<std::string> LabelSet::Qualifiers(const std::string& query) const {
  auto q = MatchTokens(query);
  std::string label, phrase;
  if (!Match(q, &label, &phrase)) return {};
  const auto words = MatchTokens(phrase);
  const auto pos = FindPhrase(q, words);
  q.erase(q.begin() + std::ptrdiff_t(pos), q.begin() + std::ptrdiff_t(pos + words.size()));
  return q;
}

std::vector<std::string> LabelSet::Ancestors(const std::string& label) const {
  std::vector<std::string> out;
  for (auto it = labels_.find(label); it != labels_.end(); it = labels_.find(it->second.parent)) {
    out.push_back(it->first);
    if (it->second.parent.empty()) break;
  }
  return out;
}

}  // namespace protofind
