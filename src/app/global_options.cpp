#include "src/app/commands.h"

namespace posetalk {

GlobalOptions& globalOptions() {
  static GlobalOptions options;
  return options;
}

}  // namespace posetalk
