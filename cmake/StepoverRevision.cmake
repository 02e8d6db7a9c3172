# Run at build time (cmake -DSOURCE_DIR=... -DOUTPUT=... -P StepoverRevision.cmake): stamps
# the git revision of the sources being built into OUTPUT, a header defining
# STEPOVER_GIT_REVISION, rewritten only when the revision changes (so that an unchanged
# tree recompiles nothing). `git describe --always --abbrev=12`, plus "-dirty" when a
# tracked file outside results/ differs from HEAD (the committed reports under results/
# are what a run rewrites; they do not make the build dirty). "unknown" outside git.
set(rev "unknown")
execute_process(COMMAND git -C "${SOURCE_DIR}" describe --always --abbrev=12
                OUTPUT_VARIABLE out OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc ERROR_QUIET)
if(rc EQUAL 0 AND NOT out STREQUAL "")
  set(rev "${out}")
  execute_process(COMMAND git -C "${SOURCE_DIR}" status --porcelain --untracked-files=no -- . ":(exclude)results"
                  OUTPUT_VARIABLE status OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc ERROR_QUIET)
  if(NOT rc EQUAL 0 OR NOT status STREQUAL "")
    set(rev "${rev}-dirty")
  endif()
endif()
file(WRITE "${OUTPUT}.tmp" "// Generated at build time by cmake/StepoverRevision.cmake.\n#define STEPOVER_GIT_REVISION \"${rev}\"\n")
execute_process(COMMAND "${CMAKE_COMMAND}" -E copy_if_different "${OUTPUT}.tmp" "${OUTPUT}")
file(REMOVE "${OUTPUT}.tmp")
