# amsim_fastdds_generate(<out_var> <idl> <out_dir>): runs fastddsgen on one IDL at build time
# and returns the generated sources in <out_var>. No -typeobject: Cyclone DDS readers reject
# Fast DDS 2.9's type-object announcements and then silently receive nothing.
find_program(FASTDDSGEN fastddsgen REQUIRED)

function(amsim_fastdds_generate out_var idl out_dir)
  get_filename_component(stem ${idl} NAME_WE)
  set(outputs ${out_dir}/${stem}.h ${out_dir}/${stem}.cxx
              ${out_dir}/${stem}PubSubTypes.h ${out_dir}/${stem}PubSubTypes.cxx)
  set(tmp_dir ${CMAKE_CURRENT_BINARY_DIR}/fastddsgen_tmp/${stem})
  add_custom_command(
    OUTPUT ${outputs}
    # fastddsgen does not create its output directory; without -t it leaves files in /tmp.
    COMMAND ${CMAKE_COMMAND} -E make_directory ${out_dir} ${tmp_dir}
    COMMAND ${FASTDDSGEN} -replace -t ${tmp_dir} -d ${out_dir} ${idl}
    DEPENDS ${idl}
    COMMENT "fastddsgen ${stem}.idl"
    VERBATIM)
  set(${out_var} ${outputs} PARENT_SCOPE)
endfunction()
