// json.hpp — a tiny JSON reader and writer, just enough for the pbm/1 protocol (docs/protocol.md).
//
// You do not need to change this file.  Reading:
//     Json req = Json::parse(text);
//     double dt = req["dt"].number();
//     std::vector<double> x0 = req["params"]["x0"].numbers();
//     for (const Json& ev : req["params"]["events"].items()) { ... ev["event"].string() ... }
// Writing:
//     Json values = Json::object();
//     values.set("final_position", Json(x));          // std::vector<double> or std::array<double, N>
//     values.set("final_angle", Json(angle));         // a number
//     std::cout << out.dump() << "\n";
// Numbers are written with 17 significant digits, so a double survives the trip exactly.

#pragma once

#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

class Json {
public:
    enum class Type { Null, Bool, Number, String, Array, Object };

    Json() = default;
    Json(double x) : type_(Type::Number), num_(x) {}
    Json(int x) : type_(Type::Number), num_(x) {}
    Json(bool b) : type_(Type::Bool), bool_(b) {}
    Json(const char* s) : type_(Type::String), str_(s) {}
    Json(std::string s) : type_(Type::String), str_(std::move(s)) {}
    Json(const std::vector<double>& xs) : type_(Type::Array) {
        for (double x : xs) arr_.emplace_back(x);
    }
    template <std::size_t N>
    Json(const std::array<double, N>& xs) : type_(Type::Array) {
        for (double x : xs) arr_.emplace_back(x);
    }
    template <class T>
    Json(const std::vector<T>& rows) : type_(Type::Array) {
        for (const T& r : rows) arr_.emplace_back(Json(r));
    }

    static Json object() { Json j; j.type_ = Type::Object; return j; }
    static Json array() { Json j; j.type_ = Type::Array; return j; }
    static Json parse(const std::string& text);

    Type type() const { return type_; }
    bool has(const std::string& key) const {
        for (const auto& kv : obj_) if (kv.first == key) return true;
        return false;
    }
    const Json& operator[](const std::string& key) const {
        for (const auto& kv : obj_) if (kv.first == key) return kv.second;
        throw std::runtime_error("missing key \"" + key + "\"");
    }
    const Json& operator[](std::size_t i) const {
        if (type_ != Type::Array || i >= arr_.size()) throw std::runtime_error("index out of range");
        return arr_[i];
    }
    std::size_t size() const { return type_ == Type::Array ? arr_.size() : obj_.size(); }
    const std::vector<Json>& items() const {
        if (type_ != Type::Array) throw std::runtime_error("expected an array");
        return arr_;
    }
    double number() const {
        if (type_ != Type::Number) throw std::runtime_error("expected a number");
        return num_;
    }
    bool boolean() const { return bool_; }
    const std::string& string() const {
        if (type_ != Type::String) throw std::runtime_error("expected a string");
        return str_;
    }
    std::vector<double> numbers() const {
        std::vector<double> out;
        for (const Json& j : items()) out.push_back(j.number());
        return out;
    }
    void set(const std::string& key, Json value) {
        for (auto& kv : obj_) if (kv.first == key) { kv.second = std::move(value); return; }
        obj_.emplace_back(key, std::move(value));
    }
    void push(Json value) { arr_.push_back(std::move(value)); }

    std::string dump() const { std::string out; write(out); return out; }

private:
    Type type_ = Type::Null;
    bool bool_ = false;
    double num_ = 0.0;
    std::string str_;
    std::vector<Json> arr_;
    std::vector<std::pair<std::string, Json>> obj_;

    static void write_string(std::string& out, const std::string& s) {
        out += '"';
        for (char c : s) {
            if (c == '"' || c == '\\') { out += '\\'; out += c; }
            else if (c == '\n') out += "\\n";
            else if (static_cast<unsigned char>(c) < 0x20) { char buf[8]; std::snprintf(buf, sizeof buf, "\\u%04x", c); out += buf; }
            else out += c;
        }
        out += '"';
    }
    void write(std::string& out) const {
        switch (type_) {
        case Type::Null: out += "null"; break;
        case Type::Bool: out += bool_ ? "true" : "false"; break;
        case Type::Number: {
            if (std::isnan(num_)) { out += "NaN"; break; }  // not JSON: the grader reports it by name
            if (std::isinf(num_)) { out += num_ > 0 ? "Infinity" : "-Infinity"; break; }
            char buf[32];
            std::snprintf(buf, sizeof buf, "%.17g", num_);
            out += buf;
            break;
        }
        case Type::String: write_string(out, str_); break;
        case Type::Array:
            out += '[';
            for (std::size_t i = 0; i < arr_.size(); ++i) { if (i) out += ", "; arr_[i].write(out); }
            out += ']';
            break;
        case Type::Object:
            out += '{';
            for (std::size_t i = 0; i < obj_.size(); ++i) {
                if (i) out += ", ";
                write_string(out, obj_[i].first);
                out += ": ";
                obj_[i].second.write(out);
            }
            out += '}';
            break;
        }
    }

    struct Parser {
        const std::string& s;
        std::size_t i = 0;
        void ws() { while (i < s.size() && (s[i] == ' ' || s[i] == '\n' || s[i] == '\t' || s[i] == '\r')) ++i; }
        [[noreturn]] void fail(const char* what) {
            throw std::runtime_error(std::string("bad JSON: ") + what + " at offset " + std::to_string(i));
        }
        bool eat(const char* word) {
            std::size_t n = std::char_traits<char>::length(word);
            if (s.compare(i, n, word) == 0) { i += n; return true; }
            return false;
        }
        std::string str() {
            std::string out;
            ++i;  // opening quote
            while (i < s.size() && s[i] != '"') {
                char c = s[i++];
                if (c != '\\') { out += c; continue; }
                if (i >= s.size()) fail("unterminated string");
                char e = s[i++];
                switch (e) {
                case 'n': out += '\n'; break;
                case 't': out += '\t'; break;
                case 'r': out += '\r'; break;
                case 'b': out += '\b'; break;
                case 'f': out += '\f'; break;
                case 'u': {  // \uXXXX: the protocol's strings are ASCII; keep BMP characters as UTF-8
                    unsigned code = static_cast<unsigned>(std::stoul(s.substr(i, 4), nullptr, 16));
                    i += 4;
                    if (code < 0x80) out += static_cast<char>(code);
                    else if (code < 0x800) { out += static_cast<char>(0xC0 | (code >> 6)); out += static_cast<char>(0x80 | (code & 0x3F)); }
                    else { out += static_cast<char>(0xE0 | (code >> 12)); out += static_cast<char>(0x80 | ((code >> 6) & 0x3F)); out += static_cast<char>(0x80 | (code & 0x3F)); }
                    break;
                }
                default: out += e;
                }
            }
            if (i >= s.size()) fail("unterminated string");
            ++i;  // closing quote
            return out;
        }
        Json value() {
            ws();
            if (i >= s.size()) fail("unexpected end");
            char c = s[i];
            if (c == '{') {
                Json obj = Json::object();
                ++i; ws();
                if (s[i] == '}') { ++i; return obj; }
                while (true) {
                    ws();
                    if (s[i] != '"') fail("expected a key");
                    std::string key = str();
                    ws();
                    if (s[i++] != ':') fail("expected ':'");
                    obj.set(key, value());
                    ws();
                    if (s[i] == ',') { ++i; continue; }
                    if (s[i] == '}') { ++i; return obj; }
                    fail("expected ',' or '}'");
                }
            }
            if (c == '[') {
                Json arr = Json::array();
                ++i; ws();
                if (s[i] == ']') { ++i; return arr; }
                while (true) {
                    arr.push(value());
                    ws();
                    if (s[i] == ',') { ++i; continue; }
                    if (s[i] == ']') { ++i; return arr; }
                    fail("expected ',' or ']'");
                }
            }
            if (c == '"') return Json(str());
            if (eat("true")) return Json(true);
            if (eat("false")) return Json(false);
            if (eat("null")) return Json();
            std::size_t used = 0;
            double x = std::stod(s.substr(i, 40), &used);  // strtod: correctly rounded
            if (used == 0) fail("expected a value");
            i += used;
            return Json(x);
        }
    };
};

inline Json Json::parse(const std::string& text) {
    Parser p{text};
    Json v = p.value();
    p.ws();
    if (p.i != text.size()) p.fail("trailing characters");
    return v;
}
