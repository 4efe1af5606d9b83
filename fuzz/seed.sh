#!/usr/bin/env bash
# Seeds every fuzz target's corpus with the project's own models and test files, so the
# campaign starts from valid and known-invalid inputs instead of from nothing.
set -euo pipefail
cd "$(dirname "$0")"
for target in parse elaborate front_end; do
    mkdir -p "corpus/$target"
    find ../models ../grammar/tests ../codegen/example/models -name '*.bg' -print0 |
        while IFS= read -r -d '' f; do
            cp "$f" "corpus/$target/$(echo "$f" | tr '/.' '__')"
        done
done
echo "seeded $(ls corpus/parse | wc -l) files per target"
