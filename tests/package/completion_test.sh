#!/usr/bin/env bash
# The bash completion that the build generates (build/apps/forestpilot.bash), loaded in bash:
# subcommands, nested subcommands and each command's own options complete; values fall back to
# file names. Usage: completion_test.sh COMPLETION_FILE FORESTPILOT
set -euo pipefail
script=$1 fp=$2
# shellcheck source=/dev/null
source "$script"
fail() { echo "FAILED: $*" >&2; exit 1; }

# completes the words given (the last one is being typed); prints the candidates
complete_words() {
  COMP_WORDS=(forestpilot "$@")
  COMP_CWORD=$#
  COMPREPLY=()
  _forestpilot
  echo "${COMPREPLY[*]}"
}
expect() {  # expect "WORDS..." -- CANDIDATES...
  local words=() got
  while [ "$1" != -- ]; do words+=("$1"); shift; done
  shift
  got=$(complete_words "${words[@]}")
  [ "$got" = "$*" ] || fail "'forestpilot ${words[*]}<TAB>' gives '$got', expected '$*'"
  echo "ok: forestpilot ${words[*]}<TAB> -> $got"
}

complete -p forestpilot | grep -q -- "-F _forestpilot" || fail "no completion registered"
expect fl -- fly
expect s -- sim studio
expect da -- dagger
expect sim r -- render
expect fly --wor -- --world
expect dagger --res -- --resume
expect sim render --ev -- --every
expect train --data x.db --la -- --lambda --label-source
expect fly --world "" --   # a value: bash's file names
expect studio "" --        # a positional (a recording): file names

# every subcommand the binary lists is offered at the top
help=$("$fp" --help)
commands=$(awk '/^Subcommands:/ { on = 1; next } on && NF { print $1 }' <<<"$help")
[ "$(wc -w <<<"$commands")" -ge 10 ] || fail "--help lists too few subcommands: '$commands'"
for command in $commands; do
  case " $(complete_words "") " in
    *" $command "*) ;;
    *) fail "subcommand '$command' of --help is not completed" ;;
  esac
done
echo "ok: every subcommand of --help completes"
