#include "common/config_loader.h"

#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace rackscan {
namespace {

bool IsIdentifierChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

// The dotted path of the field whose value or name sits at (line, column) of a text-format document, e.g.
// "server.max_message_bytes": the enclosing `name {` blocks plus the last `name:` or `name {` before the
// position. Protobuf's own messages name the field for unknown names but not for values of the wrong type.
std::string FieldPathAt(const std::string& text, int line, int column) {
  std::vector<std::string> scopes;
  std::string last_name;
  std::string identifier;
  int current_line = 0;
  int current_column = 0;
  bool in_string = false;
  char quote = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    if (current_line > line || (current_line == line && current_column >= column)) break;
    const char c = text[i];
    if (c == '\n') {
      ++current_line;
      current_column = 0;
    } else {
      ++current_column;
    }
    if (in_string) {
      if (c == '\\') {
        ++i;
        ++current_column;
      } else if (c == quote) {
        in_string = false;
      }
      continue;
    }
    if (c == '"' || c == '\'') {
      in_string = true;
      quote = c;
      identifier.clear();
    } else if (c == '#') {
      while (i + 1 < text.size() && text[i + 1] != '\n') ++i;
    } else if (IsIdentifierChar(c)) {
      identifier.push_back(c);
    } else {
      if (!identifier.empty()) last_name = identifier;
      identifier.clear();
      if (c == '{' || c == '<') {
        scopes.push_back(last_name);
        last_name.clear();
      } else if ((c == '}' || c == '>') && !scopes.empty()) {
        scopes.pop_back();
        last_name.clear();
      }
    }
  }
  if (!identifier.empty() && last_name.empty()) last_name = identifier;
  scopes.push_back(last_name);
  std::string path;
  for (const std::string& scope : scopes) {
    if (scope.empty()) continue;
    if (!path.empty()) path += ".";
    path += scope;
  }
  return path;
}

class CollectingErrorPrinter : public google::protobuf::io::ErrorCollector {
 public:
  CollectingErrorPrinter(std::string source_name, const std::string& text)
      : source_name_(std::move(source_name)), text_(text) {}

  void AddError(int line, google::protobuf::io::ColumnNumber column, const std::string& message) override {
    // protobuf counts lines and columns from 0.
    const std::string field = FieldPathAt(text_, line, column);
    errors_.push_back(absl::StrCat(source_name_, ":", line + 1, ":", column + 1, ": ",
                                   field.empty() ? "" : absl::StrCat("field '", field, "': "), message));
  }
  void AddWarning(int line, google::protobuf::io::ColumnNumber column, const std::string& message) override {
    AddError(line, column, message);
  }

  const std::vector<std::string>& errors() const { return errors_; }

 private:
  std::string source_name_;
  const std::string& text_;
  std::vector<std::string> errors_;
};

}  // namespace

absl::Status ParseTextOptions(const std::string& text, const std::string& source_name,
                              google::protobuf::Message* message) {
  message->Clear();
  CollectingErrorPrinter errors(source_name, text);
  google::protobuf::TextFormat::Parser parser;
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(text, message)) {
    return absl::InvalidArgumentError(absl::StrCat("bad options for ", message->GetDescriptor()->full_name(), ": ",
                                                   absl::StrJoin(errors.errors(), "; ")));
  }
  return absl::OkStatus();
}

absl::Status LoadTextOptionsFile(const std::string& path, google::protobuf::Message* message) {
  std::error_code error;
  const std::filesystem::file_status status = std::filesystem::status(path, error);
  if (error || !std::filesystem::exists(status)) {
    return absl::NotFoundError(absl::StrCat("cannot read options file '", path, "': it does not exist"));
  }
  // A directory opens as a stream that reads nothing, which parsed as "all defaults".
  if (!std::filesystem::is_regular_file(status)) {
    return absl::InvalidArgumentError(absl::StrCat("options file '", path, "' is not a regular file"));
  }
  std::ifstream file(path);
  if (!file) return absl::NotFoundError(absl::StrCat("cannot read options file '", path, "'"));
  std::stringstream text;
  text << file.rdbuf();
  if (file.bad()) return absl::DataLossError(absl::StrCat("reading options file '", path, "' failed"));
  return ParseTextOptions(text.str(), path, message);
}

}  // namespace rackscan
