# Sourced by the device commands: unpacks the carried MuJoCo/MJX bundle onto PYTHONPATH and
# defines `stamp`, which prefixes each line with the seconds since T0 (set by the caller).
mkdir -p /tmp/site && tar xzf .whl/site.tgz -C /tmp/site && export PYTHONPATH=$PWD:/tmp/site || exit 1
export PYTHONUNBUFFERED=1
stamp() { while IFS= read -r line; do echo "[$(( $(date +%s) - T0 ))s] $line"; done; }
