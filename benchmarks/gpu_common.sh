# Sourced by gpu_session.sh and gpu_piping.sh (set OUT first).
# The device's reply keeps at most 8 files: on exit (a timeout's TERM too) pack $OUT into one archive when it
# holds more (session 25 lost five JSON files).
pack_out() {
  if [ "$(find "$OUT" -type f | wc -l)" -gt 8 ]; then
    local t; t=$(mktemp /tmp/gpu_out.XXXXXX.tgz)
    tar czf "$t" -C "$OUT" . && find "$OUT" -mindepth 1 -delete && mv "$t" "$OUT/gpu_out.tgz"
  fi
}
trap pack_out EXIT
trap 'exit 143' TERM
