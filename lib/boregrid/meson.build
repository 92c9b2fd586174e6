# bg-version.h: the version from meson.build, beside the other headers (in
# the build tree's lib/boregrid/, so <boregrid/bg-version.h> finds it).
bg_version = meson.project_version().split('.')
bg_version_conf = configuration_data()
bg_version_conf.set('BG_VERSION', meson.project_version())
bg_version_conf.set('BG_VERSION_MAJOR', bg_version[0])
bg_version_conf.set('BG_VERSION_MINOR', bg_version[1])
bg_version_conf.set('BG_VERSION_MICRO', bg_version[2])
bg_version_h = configure_file(input : 'bg-version.h.in',
  output : 'bg-version.h', configuration : bg_version_conf)
install_headers(bg_version_h, subdir : 'boregrid')
