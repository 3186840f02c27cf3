# Build step: the installed /etc/proxguard/proxguard.yaml is config/proxguard.yaml (the demo
# configuration, simulated sensor) with
#   - sensor.source: freenect (the Kinect): an enabled service without a Kinect must fail to
#     start, not look healthy on the simulated scene;
#   - its relative robots/ and scenarios/ paths made absolute under the installed data folder
#     (relative paths resolve against the folder of the config file, /etc/proxguard once installed).
#   cmake -DIN=config/proxguard.yaml -DOUT=... -DDATADIR=/usr/share/proxguard -P InstalledConfig.cmake
file(READ "${IN}" text)
# "  source: sim               # freenect | ..." -> "  source: freenect          # freenect | ..."
string(REGEX REPLACE "(\nsensor:\n  source: )sim(     )?" "\\1freenect" out "${text}")
if(out STREQUAL text)
  message(FATAL_ERROR "${IN}: sensor.source must be the first key of sensor: and be 'sim' "
                      "(cmake/InstalledConfig.cmake makes it 'freenect' for the installed config)")
endif()
string(REGEX REPLACE "(\n[ ]*[a-z_]+:[ ]+)(robots|scenarios)/" "\\1${DATADIR}/\\2/" out "${out}")
string(PREPEND out "# Installed by the proxguard package from config/proxguard.yaml: sensor.source is freenect\n"
                   "# (the Kinect); robot and scenario paths point at ${DATADIR}.\n")
file(WRITE "${OUT}.tmp" "${out}")
file(RENAME "${OUT}.tmp" "${OUT}")
