/* Every external name of an FMU's own code (the wrapper core, the state blob, the model API,
   the generated tables) carries the FMU's model identifier: vdsiflc_plant_core_do_step. The
   sources of several FMUs then link into one binary side by side (source-code FMUs, FMI 2.0
   section 2.1, FMI 3.0 section 2.4.4), together with the FMI entry points, which carry
   FMI2_FUNCTION_PREFIX or FMI3_FUNCTION_PREFIX where the importer gives one. Included first by
   the generated model_interface.h, which defines MODEL_IDENTIFIER; tests/test_side_by_side.py
   checks that nothing else is external. */
#ifndef FMU_NAMES_H
#define FMU_NAMES_H

#define FMU_NAME_PASTE(id, name) id##_##name
#define FMU_NAME_WITH(id, name) FMU_NAME_PASTE(id, name)
#define FMU_NAME(name) FMU_NAME_WITH(MODEL_IDENTIFIER, name)

#define blob_checksum FMU_NAME(blob_checksum)
#define blob_get FMU_NAME(blob_get)
#define blob_get_f64 FMU_NAME(blob_get_f64)
#define blob_get_u64 FMU_NAME(blob_get_u64)
#define blob_put FMU_NAME(blob_put)
#define blob_put_f64 FMU_NAME(blob_put_f64)
#define blob_put_u64 FMU_NAME(blob_put_u64)
#define blob_take FMU_NAME(blob_take)
#define core_apply_start_values FMU_NAME(core_apply_start_values)
#define core_check_write FMU_NAME(core_check_write)
#define core_deserialize_state FMU_NAME(core_deserialize_state)
#define core_do_step FMU_NAME(core_do_step)
#define core_fail FMU_NAME(core_fail)
#define core_field FMU_NAME(core_field)
#define core_real_field FMU_NAME(core_real_field)
#define core_free_state FMU_NAME(core_free_state)
#define core_get_state FMU_NAME(core_get_state)
#define core_host_log FMU_NAME(core_host_log)
#define core_in_domain FMU_NAME(core_in_domain)
#define core_init FMU_NAME(core_init)
#define core_log FMU_NAME(core_log)
#define core_model_status FMU_NAME(core_model_status)
#define core_refresh_initial_outputs FMU_NAME(core_refresh_initial_outputs)
#define core_reset FMU_NAME(core_reset)
#define core_serialize_state FMU_NAME(core_serialize_state)
#define core_set_experiment FMU_NAME(core_set_experiment)
#define core_set_log_categories FMU_NAME(core_set_log_categories)
#define core_set_state FMU_NAME(core_set_state)
#define core_state_size FMU_NAME(core_state_size)
#define core_time_matches FMU_NAME(core_time_matches)
#define core_value FMU_NAME(core_value)
#define core_vlog FMU_NAME(core_vlog)
#define model_do_step FMU_NAME(model_do_step)
#define model_free FMU_NAME(model_free)
#define model_initialize FMU_NAME(model_initialize)
#define model_me_event FMU_NAME(model_me_event)
#define model_me_update FMU_NAME(model_me_update)
#define model_log_categories FMU_NAME(model_log_categories)
#define model_new FMU_NAME(model_new)
#define model_reset FMU_NAME(model_reset)
#define model_state_read FMU_NAME(model_state_read)
#define model_state_write FMU_NAME(model_state_write)
#define model_variables FMU_NAME(model_variables)
#define model_fmi3_size FMU_NAME(model_fmi3_size)
#define model_fast FMU_NAME(model_fast)

#endif /* FMU_NAMES_H */
