// `toonkit style [STYLE.json | --default]`: a style as toonkit reads it, every
// parameter written out with its value (the defaults filled in), nested as a
// style file has them; the default style when no file is given. What it
// prints is itself a style file, to start a new look from.
#include "commands.h"

#include "toonkit/registry.h"
#include "toonkit/style.h"

#include <iostream>

namespace toonkit::cli {

int run_style(const StyleArgs& args) {
    Registry& registry = Registry::global();
    for (const auto& p : args.plugins) registry.load_path(p);
    const Style style = args.style.empty() ? Style::default_style(registry) : Style::load(args.style, registry);
    std::cout << style.to_json() << "\n";
    return 0;
}

}  // namespace toonkit::cli
