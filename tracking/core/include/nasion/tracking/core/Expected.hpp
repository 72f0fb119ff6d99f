// Expected<T>: a value or an Error that says what went wrong and where (file, field, offset).
// Used by parsers and configuration code; hot paths return plain status enums instead.
#pragma once

#include <string>
#include <utility>
#include <variant>

namespace nasion::core {

struct Error {
  std::string message;  // names the file/field/offset that was bad, and why
};

template <class T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : m_v(std::move(value)) {}      // NOLINT(google-explicit-constructor)
  Expected(Error error) : m_v(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  bool ok() const { return m_v.index() == 0; }
  explicit operator bool() const { return ok(); }

  T& value() & { return std::get<0>(m_v); }
  const T& value() const& { return std::get<0>(m_v); }
  T&& value() && { return std::get<0>(std::move(m_v)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

  const Error& error() const { return std::get<1>(m_v); }

 private:
  std::variant<T, Error> m_v;
};

// Expected<void>: success or an Error.
struct Ok {};
using Status = Expected<Ok>;

inline Error makeError(std::string message) {
  return Error{std::move(message)};
}

}  // namespace nasion::core
