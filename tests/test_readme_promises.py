"""GIVEN the README THEN each behaviour it promises maps to the tests that hold it to that
promise: every phrase below must still stand in the README (a reworded promise must be
mapped again), and every test named must exist (a renamed or deleted test breaks the map).
The map is the index issue 12 asked for; tests/fc, tests/sitl, tests/gcs mirror the code."""
from __future__ import annotations

import ast
import re

import pytest

from tests.paths import README, ROOT

PROMISES = {
    # the same OpenBLAS kernels and numpy loops on every machine (session 14)
    "asks OpenBLAS for the Haswell kernels the results were flown with": [
        "tests/quadlib/test_blas.py::test_each_process_asks_for_the_haswell_kernels_numpys_avx2_loops_and_one_thread_before_numpy_loads",
        "tests/quadlib/test_blas.py::test_this_suite_runs_the_kernels_and_loops_it_asked_for",
        "tests/quadlib/test_blas.py::test_pin_asks_only_what_the_cpu_can_run_and_only_before_numpy"],
    "`NPY_DISABLE_CPU_FEATURES` or `OPENBLAS_NUM_THREADS` stands, and a fork server forks only for": [
        "tests/quadlib/test_blas.py::test_a_users_own_settings_stand",
        "tests/quadlib/test_blas.py::test_a_fork_server_serves_only_askers_with_its_own_blas_and_numpy_settings"],
    # gcs forkserver (issue 18)
    "the same code and the same bits (a\n  test compares the flight's CSV byte for byte)": [
        "tests/gcs/test_forkserver_cli.py::test_gcs_fly_with_the_export_forks_its_pair_and_flies_the_plain_bits"],
    "`--exit-with-parent` follows the command that asked for them": [
        "tests/quadlib/test_forkserver.py::test_exit_with_parent_follows_the_process_that_asked_not_the_server"],
    "(`PYTHON*`, `NUMBA_*`: `NUMBA_DISABLE_JIT=1` must not get compiled kernels) — is refused": [
        "tests/quadlib/test_forkserver.py::test_another_import_environment_gets_a_plain_python",
        "tests/quadlib/test_forkserver.py::test_no_server_or_a_stale_socket_path_gives_a_plain_python"],
    "Ctrl-C\n  stops it, after SIGTERM to the pairs it forked": [
        "tests/gcs/test_forkserver_cli.py::test_ctrl_c_stops_the_server_and_the_pairs_forked_from_it",
        "tests/quadlib/test_forkserver.py::test_a_stopped_server_stops_its_children_first"],
    # parameters, health, GPS and STATUSTEXT as PX4 serves them (issue 15)
    "The INT32 ones (CTRL_TYPE, FS_GCS_ACTION) travel bytewise as on PX4": [
        "tests/fc/test_param_store.py::test_int32_parameters_travel_bytewise_as_px4_sends_them",
        "tests/fc/test_param_store.py::test_autopilot_version_says_params_are_encoded_bytewise_not_by_c_cast",
        "tests/fc/test_third_party_params.py::test_mavsdk_reads_and_sets_int32_parameters_and_reads_floats",
        "tests/fc/test_third_party_params.py::test_mavproxy_shows_ctrl_type_2_and_its_param_set_takes_effect"],
    "a PARAM_SET whose param_type is not the\n  parameter's is refused": [
        "tests/fc/test_param_store.py::test_a_param_set_of_the_wrong_type_is_refused_with_the_old_value"],
    "MAVProxy holds every parameter about 2 s after it comes up": [
        "tests/fc/test_third_party_params.py::test_mavproxy_has_every_parameter_within_3_s_of_coming_up"],
    "the pre-arm check healthy exactly when arming would be accepted": [
        "tests/fc/test_health_and_gps.py::test_the_prearm_bit_is_healthy_exactly_when_arming_would_be_accepted",
        "tests/fc/test_health_and_gps.py::test_prearm_is_unhealthy_on_a_crashed_vehicle_whose_sensors_are_healthy",
        "tests/fc/test_third_party_health.py::test_mavsdk_health_and_gps_info_match_what_the_fc_would_do"],
    "absolute pressure, GPS, motor outputs and AHRS present and enabled, healthy while the": [
        "tests/fc/test_health_and_gps.py::test_sys_status_reports_the_simulated_sensors_present_enabled_and_healthy_and_no_geofence"],
    "no geofence present or\n  enabled, its health bit set": [
        "tests/fc/test_health_and_gps.py::test_sys_status_reports_the_simulated_sensors_present_enabled_and_healthy_and_no_geofence",
        "tests/fc/test_third_party_health.py::test_mavproxy_sees_no_fence_and_a_gps_fix"],
    "GPS_RAW_INT (2 Hz): a 3D fix, 10 satellites": [
        "tests/fc/test_health_and_gps.py::test_gps_raw_int_has_a_3d_fix_and_global_position_ints_position_from_the_same_state",
        "tests/fc/test_health_and_gps.py::test_gps_raw_int_course_is_unknown_at_rest_and_due_south_is_18000",
        "tests/fc/test_health_and_gps.py::test_gps_raw_int_streams_at_2_hz_and_answers_request_message_and_set_message_interval",
        "tests/fc/test_telemetry_values.py::test_gps_raw_int_is_the_logged_position_with_its_ground_speed_and_course",
        "tests/fc/test_third_party_health.py::test_mavsdk_health_and_gps_info_match_what_the_fc_would_do"],
    "chunks whose id is the FC run's next one": [
        "tests/fc/test_statustext.py::test_texts_of_one_length_get_ids_of_their_own_and_a_short_text_id_0",
        "tests/fc/test_statustext.py::test_ids_wrap_past_65535_to_1_never_0",
        "tests/fc/test_statustext.py::test_two_57_byte_texts_back_to_back_get_different_ids_and_reassemble_apart"],
    "A flight's end is INFO\n  when it landed where a landing was flown": [
        "tests/fc/test_statustext.py::test_a_commanded_land_after_a_takeoff_ends_at_info_severity",
        "tests/fc/test_statustext.py::test_a_completed_mission_is_info_and_a_disarm_on_command_notice",
        "tests/fc/test_statustext.py::test_a_takeoff_then_land_on_a_real_pair_ends_with_an_info_statustext"],
    # the tracking indices, the executor, PSO, the outer loop: independent oracles
    "Indices (eq 45–48) are the\n  trapezoidal integrals": [
        "tests/quadlib/test_indices.py::test_a_constant_error_gives_the_closed_forms_exactly",
        "tests/quadlib/test_indices.py::test_error_equal_to_time_gives_the_closed_forms_to_the_trapezoids_own_error",
        "tests/quadlib/test_indices.py::test_the_log_indices_take_e9_e11_e7_and_yaw_from_their_columns"],
    "velocities\n  clamped to ±0.2 of each range; particles leaving the bounds stop on them": [
        "tests/gcs/test_pso.py::test_eq_43_44_with_the_velocity_clamp_and_the_bound_rule_step_by_step",
        "tests/gcs/test_pso.py::test_one_step_from_a_chosen_swarm_by_hand"],
    "clamps tilt references at 0.5 rad": [
        "tests/fc/test_outer_loop.py::test_the_flying_step_clamps_a_10_m_step_to_half_a_radian",
        "tests/fc/test_outer_loop.py::test_a_large_position_error_saturates_both_tilts_on_half_a_radian"],
    "flown at the mission's\n  speed with raised-cosine speed-up and slow-down (peak MIS_ACCEL)": [
        "tests/fc/test_executor.py::test_each_leg_lasts_and_moves_as_its_closed_form",
        "tests/fc/test_executor.py::test_the_mission_parameters_reach_the_reference_a_flight_logs"],
    "Frames: inside `sitl/` and `fc/control/`": [
        "tests/quadlib/test_frames.py::test_enu_flu_quaternion_to_ned_frd_is_the_two_frame_changes",
        "tests/quadlib/test_frames.py::test_euler_zyx_and_rotation_matrix_are_scipys"],
    # failsafes and the campaign's fitness
    "position error past FS_POS_ERR_MAX": [
        "tests/fc/test_failsafe_logic.py::test_position_error_past_fs_pos_err_max_aborts_as_diverged_at_the_hand_computed_instant",
        "tests/fc/test_failsafes.py::test_position_error_failsafe_on_a_real_pair_set_by_param_set"],
    "flight past FS_TIME_MAX": [
        "tests/fc/test_failsafe_logic.py::test_flight_past_fs_time_max_aborts_as_diverged_within_one_control_period",
        "tests/fc/test_failsafes.py::test_flight_time_failsafe_on_a_real_pair_set_by_param_set"],
    "or land (1)": ["tests/fc/test_failsafes.py::test_ground_station_silent_with_fs_gcs_action_1_lands_where_it_was_and_disarms"],
    "plus 1000 for a flight that crashes, diverges or lands early": [
        "tests/fc/test_failsafe_logic.py::test_fitness_is_the_total_iae_plus_1000_unless_the_flight_completed",
        "tests/fc/test_failsafe_logic.py::test_touchdown_before_the_missions_landing_ends_the_flight_as_landed_early",
        "tests/fc/test_failsafes.py::test_a_real_failing_trial_scores_1000_more_than_its_iae"],
    # commands and modes, through a raw pymavlink peer
    "21196), NAV_TAKEOFF, NAV_LAND, MISSION_START": [
        "tests/fc/test_commands_and_modes.py::test_force_arm_21196_arms_without_a_mission_and_disarm_on_the_ground_is_accepted",
        "tests/fc/test_commands_and_modes.py::test_nav_takeoff_climbs_straight_up_to_the_commanded_altitude",
        "tests/fc/test_commands_and_modes.py::test_nav_land_command_descends_at_mis_land_spd_and_disarms_on_touchdown",
        "tests/fc/test_commands_and_modes.py::test_disarm_is_refused_in_the_air"],
    "via MAV_CMD_DO_SET_MODE or SET_MODE": ["tests/fc/test_commands_and_modes.py::test_each_px4_auto_sub_mode_shows_in_the_heartbeat"],
    "MAV_CMD_DO_SET_STANDARD_MODE works too": ["tests/fc/test_commands_and_modes.py::test_do_set_standard_mode_maps_to_the_px4_modes"],
    "Arming in MISSION mode starts the mission": [
        "tests/fc/test_commands_and_modes.py::test_arming_in_mission_mode_starts_the_mission",
        "tests/fc/test_commands_and_modes.py::test_armed_in_hold_the_vehicle_waits_until_mission_start"],
    "DO_SET_MISSION_CURRENT, SET_MESSAGE_INTERVAL, REQUEST_MESSAGE": [
        "tests/fc/test_commands_and_modes.py::test_do_set_mission_current_sets_the_current_item",
        "tests/fc/test_autopilot_services.py::test_set_message_interval_changes_the_rate",
        "tests/fc/test_autopilot_services.py::test_request_message_and_unknown_commands"],
    "PREFLIGHT_REBOOT_SHUTDOWN (param1 = 1, disarmed only": [
        "tests/fc/test_commands_and_modes.py::test_reboot_resets_the_vehicle_only_when_disarmed_keeping_mission_and_parameters"],
    "Every COMMAND_LONG/COMMAND_INT gets a COMMAND_ACK": [
        "tests/fc/test_commands_and_modes.py::test_every_command_gets_a_command_ack",
        "tests/fc/test_command_fields.py::test_every_hostile_value_in_every_field_gets_one_ack_and_raises_nothing",
        "tests/fc/test_hostile_peers.py::test_a_non_finite_command_field_is_refused_and_the_fc_lives"],
    # missions
    "upload, download, clear, set current": [
        "tests/fc/test_mission_protocol.py::test_mission_clear_all_empties_the_mission",
        "tests/fc/test_mission_protocol.py::test_mission_set_current_moves_the_current_item",
        "tests/fc/test_autopilot_services.py::test_mission_upload_download_round_trip"],
    "a missing item is re-requested after 0.5 s, five times": [
        "tests/fc/test_mission_protocol.py::test_a_missing_item_is_requested_again_every_half_second_five_times_then_the_upload_is_cancelled",
        "tests/fc/test_mission_server.py::test_a_missing_item_is_asked_for_five_more_times_half_a_second_apart_then_the_upload_is_cancelled"],
    "LOCAL_NED and LOCAL_ENU frames": [
        "tests/fc/test_mission_protocol.py::test_local_ned_items_round_trip_and_fly_the_local_enu_flight_bit_for_bit",
        "tests/fc/test_mission_protocol.py::test_global_items_round_trip_and_fly_to_the_same_place_as_local_enu",
        "tests/fc/test_mission_protocol.py::test_nav_loiter_time_holds_its_point_for_param1_seconds"],
    "UNSUPPORTED_FRAME, INVALID_PARAM1/2/5_X/6_Y/7": [
        "tests/fc/test_mission_protocol.py::test_an_invalid_item_gets_its_mission_ack_code_and_the_old_mission_is_kept"],
    "each item reached is reported by MISSION_ITEM_REACHED, the NAV_LAND at touchdown": [
        "tests/fc/test_telemetry_values.py::test_mission_item_reached_comes_once_per_item_as_the_reference_gets_there",
        "tests/fc/test_telemetry_values.py::test_mission_item_reached_for_the_land_item_on_touchdown"],
    "`mission_state` as PX4 reports it: NO_MISSION, NOT_STARTED, ACTIVE while the mission is\n  flown, PAUSED": [
        "tests/fc/test_mission_progress.py::test_no_mission_reads_no_mission_with_total_uint16_max",
        "tests/fc/test_mission_progress.py::test_an_uploaded_mission_reads_not_started_with_its_item_count",
        "tests/fc/test_mission_progress.py::test_every_item_is_reached_once_in_order_and_the_flight_reads_active",
        "tests/fc/test_mission_progress.py::test_a_mission_switched_to_hold_reads_paused_and_not_complete",
        "tests/fc/test_mission_progress.py::test_completion_is_published_at_touchdown_and_persists_after_landing",
        "tests/fc/test_mission_progress.py::test_a_restart_clears_completion_and_reports_every_item_again",
        "tests/fc/test_mission_progress.py::test_a_new_mission_clears_completion",
        "tests/fc/test_mission_progress.py::test_setting_the_current_item_clears_completion",
        ("tests/fc/test_mission_protocol.py::"
         "test_a_mission_flown_to_touchdown_reports_every_item_reached_and_stays_complete_after_landing")],
    "so MAVSDK's `MissionRaw.mission_progress()` counts up to the total and\n  `Mission.is_mission_finished()` holds after landing": [
        ("tests/fc/test_third_party_mavsdk.py::"
         "test_mavsdk_mission_progress_counts_up_to_total_and_the_mission_is_finished_after_landing")],
    "it is kept and downloaded as sent, but not flown": [
        ("tests/fc/test_third_party_mavproxy_missions.py::"
         "test_mavproxy_wp_load_of_our_export_flies_the_yaml_flight_bit_for_bit_and_wp_save_round_trips"),
        "tests/fc/test_third_party_mavproxy_missions.py::test_a_home_item_is_passed_over_only_at_this_vehicles_home"],
    "so `ftp list /` and\n  `ftp get flight-0001.npy` work in MAVProxy": [
        "tests/fc/test_mavftp.py::test_list_gives_files_with_sizes_and_folders_then_eof",
        "tests/fc/test_mavftp.py::test_open_read_and_burst_read_give_the_file_byte_for_byte",
        "tests/fc/test_mavftp.py::test_crc32_is_the_one_px4_and_ardupilot_send",
        ("tests/fc/test_mavftp.py::"
         "test_mavproxy_gets_its_parameters_within_3_s_lists_and_fetches_a_flight_log_byte_identical")],
    "Every write (create, write, remove, mkdir,\n  rmdir, truncate, rename, open for writing) is NAKed FileProtected": [
        "tests/fc/test_mavftp.py::test_every_write_is_refused_as_write_protected_and_changes_nothing",
        "tests/fc/test_mavftp.py::test_an_unknown_opcode_is_nakked_as_unknown",
        "tests/fc/test_mavftp.py::test_a_path_out_of_the_folder_or_virtual_or_missing_is_not_found",
        "tests/fc/test_mavftp.py::test_a_symlink_out_of_the_folder_is_neither_listed_nor_opened",
        "tests/fc/test_mavftp.py::test_a_size_past_the_239_data_bytes_is_an_invalid_data_size",
        "tests/fc/test_mavftp.py::test_reads_need_an_open_session_of_the_same_ground_station",
        "tests/fc/test_mavftp.py::test_random_requests_get_a_reply_to_their_own_seq_and_never_raise",
        "tests/fc/test_mavftp.py::test_raw_hostile_ftp_requests_get_naks_and_the_fc_flies_on"],
    "At most 4 sessions (the client's session\n  byte, per ground station); one idle for 10 s gives its place": [
        "tests/fc/test_mavftp.py::test_sessions_are_bounded_and_an_idle_one_gives_its_place"],
    # telemetry values
    "ATTITUDE, LOCAL_POSITION_NED, GLOBAL_POSITION_INT, HOME_POSITION, EXTENDED_SYS_STATE,\n  MISSION_CURRENT, POSITION_TARGET_LOCAL_NED": [
        "tests/fc/test_telemetry_values.py::test_attitude_is_the_logged_attitude_in_frd_ned",
        "tests/fc/test_telemetry_values.py::test_local_position_ned_is_the_logged_state_in_ned",
        "tests/fc/test_telemetry_values.py::test_global_position_int_is_the_home_plus_the_local_position_on_the_tangent_plane",
        "tests/fc/test_telemetry_values.py::test_position_target_local_ned_is_the_logged_reference_in_ned",
        "tests/fc/test_telemetry_values.py::test_home_position_is_the_home_given_and_global_position_at_rest_is_its_tangent_plane",
        "tests/fc/test_mission_protocol.py::test_home_position_without_home_is_the_documented_default"],
    # links, hostile peers
    "it cannot be switched off": [
        "tests/fc/test_command_fields.py::test_the_heartbeat_cannot_be_switched_off_or_slowed_below_1_hz",
        "tests/fc/test_hostile_peers.py::test_heartbeat_off_is_refused_and_it_keeps_beating"],
    "it receives on 127.0.0.1:18570+10·I": ["tests/fc/test_hostile_peers.py::test_the_ground_station_port_listens_on_loopback_only"],
    "A second FC on a busy instance is refused in one line": [
        "tests/fc/test_hostile_peers.py::test_a_second_flight_controller_on_a_busy_instance_is_refused_in_one_line"],
    "the 16 heard most\n  recently": ["tests/fc/test_hostile_peers.py::test_telemetry_goes_to_the_most_recent_peers_only"],
    "An exception in any one\n  datagram's handler is caught": [
        "tests/fc/test_hostile_peers.py::test_thousands_of_malformed_datagrams_while_idle_change_no_bit",
        "tests/fc/test_hostile_peers.py::test_idle_commanding_datagrams_never_kill_the_fc_and_with_a_key_change_nothing"],
    "The one whose write armed it is **in control of that flight**": [
        "tests/fc/test_authority.py::test_the_one_that_armed_is_in_control_and_the_others_are_refused_their_way",
        "tests/fc/test_who_commands.py::test_in_flight_another_ground_station_cannot_disarm_land_or_rewrite",
        "tests/fc/test_hostile_peers.py::test_thousands_of_datagrams_commanding_ones_too_during_a_flight_change_no_bit"],
    "unless the one in control has been silent for 5 s": [
        "tests/fc/test_authority.py::test_a_silent_ground_station_in_control_can_be_taken_over_and_disarming_frees_everyone"],
    "only writes signed with the key pass; unsigned, wrongly signed and replayed ones": [
        "tests/fc/test_authority.py::test_with_a_key_only_writes_signed_with_it_pass",
        "tests/fc/test_authority.py::test_a_replayed_signed_write_is_refused",
        "tests/fc/test_who_commands.py::test_without_the_key_every_write_is_refused_and_telemetry_still_flows",
        "tests/fc/test_who_commands.py::test_pymavlinks_own_signing_with_the_key_commands"],
    "Everything the FC sends is\n    signed": ["tests/fc/test_authority.py::test_the_fc_signs_what_it_sends_once_it_has_a_key"],
    "SETUP_SIGNING sets the key while disarmed if none is set": [
        "tests/fc/test_authority.py::test_setup_signing_sets_a_key_while_disarmed_then_only_its_signed_writes_pass",
        "tests/fc/test_authority.py::test_setup_signing_is_refused_while_armed_or_unsigned_and_removed_only_signed"],
    "`gcs launch/fly/upload --signing-key FILE` sign with the\n    same key": [
        "tests/fc/test_who_commands.py::test_the_signed_ground_station_flies_the_bits_of_a_clean_flight",
        "tests/gcs/test_signing_cli.py::test_gcs_fly_with_a_signing_key_flies_a_signed_pair"],
    "printable ASCII characters without spaces": [
        "tests/fc/test_who_commands.py::test_a_bad_key_file_is_refused_in_one_line"],
    "`python -m pytest -m long`": [
        "tests/fc/test_hostile_peers.py::test_long_fuzz_ten_times_as_many_idle_and_in_flight"],
    "nobody else may step, reset or retarget it": [
        "tests/sitl/test_lockstep_udp.py::test_a_second_peer_cannot_reset_step_or_steal_a_vehicle_in_flight"],
    "once the FC has sent no HEARTBEAT for 3 s": ["tests/gcs/test_liveness.py::test_gcs_fly_reports_a_silent_flight_controller_in_seconds"],
    # the simulator
    "gust and noise generators re-seeded": [
        "tests/sitl/test_disturbances_and_crash.py::test_a_reset_reseeds_the_noise_so_two_flights_report_identical_samples_and_another_seed_differs"],
    "`drag_quadratic_n_s2_m2`": [
        "tests/sitl/test_disturbances_and_crash.py::test_quadratic_drag_decelerates_a_coasting_vehicle_as_v0_over_1_plus_k_v0_t_over_m",
        "tests/sitl/test_disturbances_and_crash.py::test_quadratic_drag_gives_a_falling_vehicle_the_terminal_velocity_sqrt_mg_over_k"],
    "or upside down is a crash": [
        "tests/sitl/test_disturbances_and_crash.py::test_touching_the_ground_upside_down_is_a_crash_even_at_walking_pace",
        "tests/sitl/test_disturbances_and_crash.py::test_an_upside_down_touchdown_is_a_crash_reported_by_statustext_and_quality_minus_1_then_frozen"],
    "[--speedup 0] [--start-ned N,E,D] [--start-yaw-deg 90] [--resend-ms 10]": [
        "tests/sitl/test_flags.py::test_start_ned_and_start_yaw_deg_set_the_first_state",
        "tests/sitl/test_flags.py::test_physics_hz_sets_the_rk4_step",
        "tests/sitl/test_flags.py::test_resend_ms_is_the_silence_after_which_the_state_is_sent_again",
        "tests/sitl/test_lockstep_udp.py::test_speedup_one_paces_to_wall_clock_without_changing_bits"],
    "[--vehicle FILE] [--control-hz 250] [--sysid 1] [--out udp:HOST:PORT]...": [
        "tests/fc/test_flags.py::test_sysid_is_the_system_every_message_comes_from",
        "tests/fc/test_flags.py::test_out_sends_telemetry_to_the_extra_endpoint_too",
        "tests/fc/test_flags.py::test_home_is_the_home_position_and_the_origin_of_global_positions",
        "tests/fc/test_flags.py::test_control_hz_sets_the_period_of_the_flight_and_its_log",
        "tests/fc/test_flags.py::test_gains_and_vehicle_set_the_law_and_its_model_as_the_hover_offset_shows",
        "tests/fc/test_flags.py::test_log_dir_gets_each_flight_as_npy_with_its_json_metadata"],
    # the ground station
    "python -m gcs export missions/figure8.yaml --format plan|waypoints -o FILE": [
        "tests/gcs/test_export_and_launch.py::test_export_plan_writes_qgroundcontrol_json_with_the_figure8_items",
        "tests/gcs/test_export_and_launch.py::test_export_waypoints_writes_qgc_wpl_110_with_the_home_line_first"],
    "each latitude and longitude there gives\n  back the mission's own 1e-7 degree whether the reader rounds": [
        "tests/gcs/test_missionfile.py::test_waypoints_coordinates_give_the_same_integer_to_readers_that_truncate_or_round",
        ("tests/fc/test_third_party_mavproxy_missions.py::"
         "test_mavproxy_wp_load_of_our_export_flies_the_yaml_flight_bit_for_bit_and_wp_save_round_trips")],
    "`launch` starts a pair, prints where QGC/MAVProxy/MAVSDK connect, stops both on Ctrl-C.": [
        "tests/gcs/test_launch.py::test_launch_serves_a_ground_station_and_ctrl_c_stops_everything",
        "tests/gcs/test_export_and_launch.py::test_launch_prints_where_ground_stations_connect",
        "tests/gcs/test_export_and_launch.py::test_launch_speedup_paces_the_flight_to_that_multiple_of_real_time"],
    "a dead or hung pair is restarted and its\n  trial re-flown": [
        "tests/gcs/test_campaign.py::test_a_flight_controller_killed_mid_campaign_is_restarted_and_its_trial_reflown",
        "tests/gcs/test_hung_pair.py::test_a_hung_flight_controller_is_replaced_and_its_trial_reflown_with_the_same_result"],
    "a worker running other code refuses the trial": [
        "tests/gcs/test_cluster.py::test_a_worker_running_other_code_refuses_the_trial_and_nothing_flies"],
    # the ground-station CLI: launch's banner and echo, instances, defaults, exit statuses
    "It prints the exact connect string of each client for its instance": [
        "tests/gcs/test_export_and_launch.py::test_launch_prints_where_ground_stations_connect",
        "tests/gcs/test_export_and_launch.py::test_the_qgroundcontrol_line_says_whether_its_default_link_is_enough",
        "tests/gcs/test_export_and_launch.py::test_the_mavsdk_string_launch_prints_connects_mavsdk"],
    "copies the flight controller's and the simulator's own lines": [
        "tests/gcs/test_export_and_launch.py::test_launch_copies_the_flight_controllers_own_lines_to_its_stderr_as_they_come",
        "tests/gcs/test_processes.py::test_a_childs_lines_are_echoed_with_its_prefix_unless_it_wrote_it"],
    "a stderr that blocks never\n  holds up the two processes": [
        "tests/gcs/test_processes.py::test_an_echo_stream_that_blocks_never_blocks_the_child"],
    "The pairs `fly` and `tune` start take the first free instances from\n  `--instance` up": [
        "tests/gcs/test_cli_conventions.py::test_fly_claims_the_first_free_instance_from_its_instance_flag",
        "tests/gcs/test_cli_conventions.py::test_tune_from_any_directory_prints_a_line_per_iteration_off_a_terminal"],
    "`python -m gcs fly` and `python -m gcs tune` find it outside the checkout": [
        "tests/gcs/test_cli_conventions.py::test_fly_from_any_directory_flies_the_figure8_with_the_law_the_gains_file_names",
        "tests/gcs/test_cli_conventions.py::test_tune_from_any_directory_prints_a_line_per_iteration_off_a_terminal"],
    "a file naming another law than `--controller` is refused in one line": [
        "tests/gcs/test_cli_conventions.py::test_fly_from_any_directory_flies_the_figure8_with_the_law_the_gains_file_names",
        "tests/gcs/test_cli_conventions.py::test_a_gains_file_for_another_law_than_controller_is_refused_in_one_line"],
    "anywhere else (a CI log, a file) one line per iteration": [
        "tests/gcs/test_cli_conventions.py::test_tune_from_any_directory_prints_a_line_per_iteration_off_a_terminal",
        "tests/gcs/test_cli_conventions.py::test_the_progress_bar_redraws_in_place_on_a_terminal"],
    "and COMMAND --help: every option, with its default": [
        "tests/gcs/test_cli_conventions.py::test_version_is_the_projects_version",
        "tests/gcs/test_cli_conventions.py::test_every_option_has_help_and_shows_its_default"],
    "**Exit status**, the same for every subcommand": [
        "tests/gcs/test_cli_conventions.py::test_a_port_in_use_is_one_line_and_status_1",
        "tests/gcs/test_cli_conventions.py::test_launch_on_a_busy_instance_prints_no_banner_and_exits_1_with_the_fcs_reason",
        "tests/gcs/test_cli_conventions.py::test_bad_usage_is_status_2",
        "tests/gcs/test_cli_conventions.py::test_a_campaign_folder_without_resume_is_status_2",
        "tests/gcs/test_cli_conventions.py::test_ctrl_c_during_a_flight_is_status_130_and_stops_the_pair",
        "tests/gcs/test_cli.py::test_bad_inputs_get_one_line_and_status_2",
        "tests/gcs/test_launch.py::test_launch_serves_a_ground_station_and_ctrl_c_stops_everything"],
    "`--speedup 1` paces simulated time to the wall clock": [
        "tests/sitl/test_lockstep_udp.py::test_speedup_one_paces_to_wall_clock_without_changing_bits",
        "tests/gcs/test_launch_pacing.py::test_each_flight_after_an_idle_pair_takes_its_own_duration_over_the_speedup"],
    # connecting a ground station: the README's recipes with the real clients
    "on instance 3, `QGroundControl: its default link listens on 14550, not 14580:": [
        "tests/gcs/test_export_and_launch.py::test_the_qgroundcontrol_line_says_whether_its_default_link_is_enough"],
    "wp load f8.waypoints": [
        "tests/gcs/test_ground_station_recipes.py::test_mavproxy_wp_load_uploads_the_exported_waypoints_file"],
    "param show NAME, param set NAME VALUE": [
        "tests/gcs/test_ground_station_recipes.py::test_mavproxy_shows_and_sets_a_parameter_arms_and_long_mission_start_flies_the_mission"],
    "or `long DO_SET_MODE 1 4 4` (AUTO.MISSION) before `arm throttle`": [
        "tests/gcs/test_ground_station_recipes.py::test_mavproxy_do_set_mode_1_4_4_then_arm_starts_the_mission"],
    "**MAVProxy's `mode MISSION` and `mode LOITER` fail for\nevery PX4 vehicle**": [
        "tests/gcs/test_ground_station_recipes.py::test_mavproxy_mode_by_name_fails_for_a_px4_vehicle_and_sends_nothing"],
    'sdk.add_any_connection("udpin://0.0.0.0:14550")': [
        "tests/gcs/test_ground_station_recipes.py::test_the_readme_mavsdk_snippet_uploads_the_exported_plan_and_flies_it",
        "tests/gcs/test_export_and_launch.py::test_the_mavsdk_string_launch_prints_connects_mavsdk"],
    'fc.set_mode("MISSION")': [
        "tests/gcs/test_ground_station_recipes.py::test_the_readme_pymavlink_snippet_flies_an_uploaded_mission"],
    "is refused with one line naming the file and the\n  key, exit status 2": [
        "tests/quadlib/test_bad_files.py::test_plan_corpus",
        "tests/quadlib/test_bad_files.py::test_a_binary_file_on_the_command_line_gets_one_line_and_status_2"],
    # PX4's modes and commands (issue 15 item 7): sans-I/O and MAVSDK on a real pair
    'then the mode becomes AUTO.LOITER': [
        'tests/fc/test_px4_modes.py::test_takeoff_without_an_altitude_climbs_to_mis_takeoff_alt_then_holds_in_loiter',
        'tests/fc/test_third_party_mavsdk_modes.py::test_mavsdk_sets_the_takeoff_altitude_arms_takes_off_holds_in_loiter_and_lands'],
    'RTL climbs to RTL_RETURN_ALT above home if lower (default 5 m': [
        'tests/fc/test_px4_modes.py::test_rtl_climbs_to_rtl_return_alt_flies_home_level_lands_and_disarms',
        'tests/fc/test_px4_modes.py::test_rtl_above_rtl_return_alt_flies_home_at_its_height',
        'tests/fc/test_px4_modes.py::test_rtl_on_the_ground_is_denied_with_the_reason',
        'tests/fc/test_px4_modes.py::test_rtl_by_set_mode_in_flight_returns',
        'tests/fc/test_third_party_mavsdk_modes.py::test_mavsdk_return_to_launch_ends_at_home_on_the_ground_disarmed',
        'tests/fc/test_third_party_mavproxy_modes.py::test_mavproxy_arms_without_a_mission_takes_off_returns_home_and_is_told_why_offboard_is_refused'],
    'OFFBOARD flies SET_POSITION_TARGET_LOCAL_NED setpoints (MAV_FRAME_LOCAL_NED,': [
        'tests/fc/test_px4_modes.py::test_offboard_position_setpoints_are_flown_to_and_held',
        'tests/fc/test_px4_modes.py::test_offboard_velocity_setpoint_ramps_at_mis_accel_and_integrates',
        'tests/fc/test_px4_modes.py::test_a_hostile_setpoint_is_refused_with_the_reason_and_not_flown',
        'tests/fc/test_px4_modes.py::test_set_mode_message_enters_offboard_and_arming_in_offboard_starts_the_flight',
        'tests/fc/test_third_party_mavsdk_modes.py::test_mavsdk_offboard_flies_a_square_of_position_setpoints'],
    'OFFBOARD is entered only with a setpoint in the last 0.5 s': [
        'tests/fc/test_px4_modes.py::test_offboard_is_refused_without_setpoints_streaming'],
    'with no setpoint for 0.5 s the vehicle holds in AUTO.LOITER': [
        'tests/fc/test_px4_modes.py::test_offboard_setpoints_lost_for_half_a_second_hold_in_loiter'],
    'Setpoints are writes, gated': [
        'tests/fc/test_px4_modes.py::test_setpoints_are_a_write_the_authority_gates'],
    'in MISSION mode a valid mission too': [
        'tests/fc/test_state_machine.py::test_arming_in_mission_mode_needs_a_mission_with_nav_takeoff_first_and_nav_land_last',
        'tests/fc/test_state_machine.py::test_arming_in_hold_needs_no_mission_as_on_px4',
        'tests/fc/test_px4_modes.py::test_arming_without_a_mission_is_accepted_and_flies_nothing',
        'tests/fc/test_px4_modes.py::test_mission_start_without_a_mission_is_denied_with_the_reason',
        'tests/fc/test_autopilot_services.py::test_arm_in_mission_mode_is_refused_without_a_mission'],
    'NAV_RETURN_TO_LAUNCH, DO_REPOSITION, DO_CHANGE_SPEED': [
        'tests/fc/test_px4_modes.py::test_rtl_climbs_to_rtl_return_alt_flies_home_level_lands_and_disarms',
        'tests/fc/test_px4_modes.py::test_reposition_by_command_int_flies_to_the_point_and_holds_in_loiter',
        'tests/fc/test_px4_modes.py::test_change_speed_in_a_mission_flies_the_rest_of_it_at_that_speed'],
    'for COM_DISARM_PRFLT seconds (default 10; 0 or less: never)': [
        'tests/fc/test_px4_modes.py::test_armed_on_the_ground_without_taking_off_disarms_after_com_disarm_prflt',
        'tests/fc/test_px4_modes.py::test_com_disarm_prflt_zero_or_negative_never_disarms',
        'tests/fc/test_px4_modes.py::test_com_disarm_prflt_does_not_disarm_a_vehicle_in_the_air',
        'tests/fc/test_px4_modes.py::test_a_flight_that_never_leaves_the_ground_ends_auto_disarmed_with_its_log'],
    'without one (NaN) it is MIS_TAKEOFF_ALT (default 2.5 m)': [
        'tests/fc/test_px4_modes.py::test_takeoff_without_an_altitude_climbs_to_mis_takeoff_alt_then_holds_in_loiter',
        'tests/fc/test_third_party_mavsdk_modes.py::test_mavsdk_sets_the_takeoff_altitude_arms_takes_off_holds_in_loiter_and_lands'],
    'DO_REPOSITION (in flight) flies to its latitude, longitude and altitude': [
        'tests/fc/test_px4_modes.py::test_reposition_by_command_int_flies_to_the_point_and_holds_in_loiter',
        'tests/fc/test_px4_modes.py::test_reposition_by_command_long_with_nan_latitude_and_longitude_keeps_the_horizontal_position',
        'tests/fc/test_px4_modes.py::test_reposition_relative_frame_int32_max_and_param1_speed',
        'tests/fc/test_px4_modes.py::test_a_hostile_reposition_is_denied_with_the_reason_and_the_vehicle_holds',
        'tests/fc/test_px4_modes.py::test_reposition_on_the_ground_is_denied_with_the_reason',
        'tests/fc/test_third_party_mavsdk_modes.py::test_mavsdk_goto_location_reaches_the_point_and_holds'],
    'DO_CHANGE_SPEED (param2, m/s, in (0, 10]; −1 back to MIS_CRUISE_SPD)': [
        'tests/fc/test_px4_modes.py::test_change_speed_in_a_mission_flies_the_rest_of_it_at_that_speed',
        'tests/fc/test_px4_modes.py::test_change_speed_then_a_goto_flies_at_it',
        'tests/fc/test_px4_modes.py::test_a_hostile_change_speed_is_denied_with_the_reason',
        'tests/fc/test_px4_modes.py::test_change_speed_minus_one_goes_back_to_mis_cruise_spd'],
    'DO_ORBIT is refused': [
        'tests/fc/test_px4_modes.py::test_orbit_is_refused_unsupported_with_the_reason'],
    'ones get UNSUPPORTED and a STATUSTEXT naming them': [
        'tests/fc/test_commands.py::test_a_command_not_served_is_acknowledged_unsupported',
        'tests/fc/test_px4_modes.py::test_a_mode_not_flown_is_denied_with_the_reason'],
}


def functions_of(path: str) -> set[str]:
    tree = ast.parse((ROOT / path).read_text())
    return {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name.startswith("test_")}


def squash(text: str) -> str:
    return re.sub(r"\s+", " ", text)


@pytest.mark.parametrize("promise", list(PROMISES))
def test_the_promise_stands_in_the_readme_and_its_tests_exist(promise):
    assert squash(promise) in squash(README.read_text()), f"the README no longer says {promise!r}"
    missing = [t for t in PROMISES[promise] if t.split("::")[1] not in functions_of(t.split("::")[0])]
    assert missing == []
