// The console's option table for tests/options (docs/console.md).
#include "semvs/common/option_table.h"
#include "semvs/console/options.h"

namespace semvs {
OptionDoc OptionDocOf_console() { return {"console", "docs/console.md", console::ConsoleOptionTable().Markdown()}; }
}  // namespace semvs
