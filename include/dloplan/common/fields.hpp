#pragma once

// One list of a struct's fields, written once beside its members (as Drake's
// Serialize(Archive*)). A struct with one has
//
//   template <class Self, class Visit>
//   static void fields(Self& self, Visit&& visit);
//
// that calls visit(name, self.member) for every member, in order, or, for an option,
// visit(name, self.member, range) with the values it may take. `Self` is the struct or a const
// one, so that the same list is read from and written to. The name is the task file's key.
// Users: the struct's isValid (src/common/field_check.hpp), the task reader
// (src/io/json_reader.hpp, readFields), the messages between processes (src/common/distributed.hpp,
// putFields/getFields) and the plan file's stats. A new field is then one line of the list.

#include "dloplan/common/range.hpp"
