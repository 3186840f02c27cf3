# Build step: the installed /etc/proxguard/proxguard.yaml is config/proxguard.yaml with its
# relative robots/ and scenarios/ paths made absolute under the installed data folder (relative
# paths resolve against the folder of the config file, which is /etc/proxguard once installed).
#   cmake -DIN=config/proxguard.yaml -DOUT=... -DDATADIR=/usr/share/proxguard -P InstalledConfig.cmake
file(READ "${IN}" text)
string(REGEX REPLACE "(\n[ ]*[a-z_]+:[ ]+)(robots|scenarios)/" "\\1${DATADIR}/\\2/" text "${text}")
string(PREPEND text "# Installed by the proxguard package from config/proxguard.yaml: paths point at ${DATADIR}.\n")
file(WRITE "${OUT}.tmp" "${text}")
file(RENAME "${OUT}.tmp" "${OUT}")
