# tsdslam SLAM settings. Every key is optional: a missing key keeps its default.

grid:
  # edge length of a TSD cell
  cell_size_m: 0.025
  # cells per partition side (power of two); partitions are allocated on first touch
  partition_cells: 32
  # truncation radius of the signed distance
  truncation_m: 0.075
  # inferred distances deeper behind a surface never erase observed free space (keep below half the thinnest wall)
  thin_wall_depth_m: 0.025
  # cap of a cell's running-average weight (lower adapts faster to change)
  max_weight: 32

integration:
  # returns farther than this are not integrated (they still clear free space)
  max_range_m: 30
  # beams without a return clear free space up to this range (0: off)
  no_return_clear_m: 3
  # range denoising before integration: beams on each side in a return's line fit (0: off)
  smoothing_half_window_beams: 3
  # a fit with a larger RMS residual is a corner or clutter and keeps its ranges
  smoothing_max_residual_m: 0.02
  # observations farther than this weigh (this / distance)^2 (0: all alike)
  full_weight_range_m: 8
  # the thin-wall guard holds only against evidence weighing at least this multiple of the new observation (0: always)
  guard_min_weight_ratio: 4
  # free space is carved up to this range only; farther, a return updates only far_free_band_m in front of it and the band behind (0: whole rays)
  carve_max_range_m: 0
  # the free band in front of a return beyond carve_max_range_m
  far_free_band_m: 0.3

localizer:
  # range denoising before matching: beams on each side in a return's line fit (0: off)
  smoothing_half_window_beams: 3
  # a fit with a larger RMS residual keeps its ranges
  smoothing_max_residual_m: 0.02
  # with odometry, a scan that failed registration is integrated at the prediction unless it contradicts the map
  integrate_unregistered: true
  # a search result far from the odometry prediction is checked by ICP from the prediction: inliers lost per squared sigma of distance (0: off)
  prediction_check_weight: 1
  # ... done when the search moved the pose more than this many prior sigmas
  prediction_check_min_sigma: 0
  # predict the pose from the scans' odometry when present
  use_odometry: true
  # scan points farther than this are not matched
  match_max_range_m: 30
  # the virtual scan widens the sensor's field of view by this on each side
  model_fov_margin_rad: 0.35
  # largest angle between two rays of the virtual scan
  model_max_increment_rad: 0.00873
  # smallest angle between two rays of the virtual scan (denser sensors get a sparser model)
  model_min_increment_rad: 0.00873
  # scan points entering ICP at most, evenly subsampled (0: all)
  match_max_points: 400
  # integrate a scan only after this much translation since the last integrated one
  integrate_min_translation_m: 0.05
  # ... or this much rotation (compared as |sin|)
  integrate_min_rotation_rad: 0.03
  # pre-align every scan with the correlative search before ICP
  use_correlative: true
  # a return ending this much in front of the mapped surface on its bearing contradicts observed free space
  contradiction_margin_m: 0.3
  # a failed registration is integrated at the prediction only up to this fraction of contradicting returns
  guard_max_contradiction_ratio: 0.3
  # registration guard (tilted LIDAR): a suspended robot integrates again after this many clean scans in a row (0: guard off)
  guard_resume_scans: 10
  # guard evidence per scan: phantom ratio (capped) minus this; also the most phantoms a clean scan has
  guard_phantom_bias: 0.025
  # a scan's phantom ratio adds at most this to the evidence
  guard_phantom_cap: 0.08
  # above this evidence the robot is suspended (nothing integrated, reported lost)
  guard_suspend_evidence: 0.12
  # a clean scan contradicts the map with at most this fraction of its returns
  guard_resume_max_contradiction_ratio: 0.2
  # a phantom's beam kept its range within this since its reference scan ...
  phantom_range_tolerance_m: 0.05
  # ... while the reference end point lies this far off the surface seen now ...
  phantom_min_offset_m: 0.1
  # ... plus this fraction of the travel since the reference
  phantom_odometry_error: 0.15
  # only phantoms on surfaces at least this wide count (a robot keeping pace ahead is narrower)
  phantom_min_width_m: 1
  # with odometry, ICP from the prediction first and the correlative search only when that fails (faster, less accurate on intel)
  icp_first: false
  # icp_first by itself for streams whose scans come at most this far apart on average (0: never)
  icp_first_max_interval_s: 0.1
  # with icp_first, also search when ICP matched less than this fraction of the points
  icp_first_min_inlier_ratio: 0.7
  # correlative window half-width without odometry
  no_odometry_window_translation_m: 0.8
  # correlative window half-angle without odometry
  no_odometry_window_rotation_rad: 0.45
  # after this many failed registrations in a row the search widens to the lost window (0: never)
  lost_after_failed_scans: 0
  # lost: correlative window half-width, and both stages' prior sigma
  lost_window_translation_m: 1
  # lost: correlative window half-angle, and both stages' prior sigma (a slipped heading)
  lost_window_rotation_rad: 0.8
  # lost: the wide search's match is taken only when ICP matched at least this fraction of the scan
  lost_min_inlier_ratio: 0.7
  # uncertainty of the prediction without odometry
  no_odometry_sigma_translation_m: 0.5
  # uncertainty of the predicted heading without odometry
  no_odometry_sigma_rotation_rad: 0.3
  # virtual-scan rays give up after this distance
  raycast_max_range_m: 30
  # with odometry, a registration whose weakest direction has less than this fraction of its strongest's information keeps its correction along it only in proportion (corridors; 0: off)
  weak_direction_ratio: 0

registration:
  # ICP iterations at most
  max_iterations: 40
  # correspondence distance gate of the first ICP iteration
  initial_gate_m: 0.15
  # the gate shrinks to this
  final_gate_m: 0.06
  # factor applied to the gate each iteration
  gate_shrink_per_iteration: 0.8
  # scale of the Cauchy weight on point-to-line residuals
  cauchy_scale_m: 0.03
  # ICP stops when an update moves less than this ...
  converged_translation_m: 0.0001
  # ... and turns less than this
  converged_rotation_rad: 0.0001
  # expected noise of a point-to-line residual
  point_sigma_m: 0.02
  # uncertainty of the odometry prediction (decides unconstrained directions)
  prior_sigma_translation_m: 0.05
  # uncertainty of the odometry heading
  prior_sigma_rotation_rad: 0.03
  # a translation direction seen by less point information than this many facing matches keeps the guess (0: off)
  degenerate_min_points: 0
  # how firmly the guess is kept along such a degenerate direction
  degenerate_sigma_m: 0.005
  # a registration with fewer inliers is judged failed (not integrated)
  min_inliers: 20
  # ... or with a smaller fraction of the scan matched
  min_inlier_ratio: 0.1
  # ... or with a larger point-to-line RMS
  max_rms_m: 0.08

correlative:
  # search half-width around the odometry prediction
  window_translation_m: 0.3
  # search half-angle around the predicted heading
  window_rotation_rad: 0.17
  # coarse search step (and likelihood kernel width)
  coarse_step_m: 0.08
  # coarse angular step
  coarse_step_rad: 0.025
  # fine search step
  fine_step_m: 0.02
  # fine angular step
  fine_step_rad: 0.005
  # the fine search spans this fraction of a coarse step on each side of a candidate (0.6: a fifth of the fine work)
  fine_window_fraction: 1
  # the fine search reads the likelihood field bilinearly (smooth in the pose) instead of at the point's cell
  interpolate_fine: true
  # coarse candidates refined at the fine level
  candidates: 3
  # scan points used by the search at most (evenly subsampled)
  max_points: 180
  # prior towards the prediction: translation sigma
  prior_sigma_translation_m: 0.1
  # prior towards the prediction: heading sigma
  prior_sigma_rotation_rad: 0.05
  # score lost per squared sigma away from the prediction
  prior_weight: 0.01

loop_closure:
  # match new scans against submaps around older, nearby poses and correct the pose graph and the map
  enabled: true
  # older poses within this (plus the search window) of a new one are candidates
  search_radius_m: 2
  # a robot's own pose is a candidate only after this much driving since it
  min_travel_m: 10
  # attempt a closure after at most every this much driving
  attempt_every_m: 0.5
  # an integrated scan becomes a graph node this far from its robot's last node ...
  node_min_travel_m: 0.2
  # ... or turned this much
  node_min_rotation_rad: 0.1
  # a node this near an older node that keeps its scan (and ...) is covered: it lets its scan go (0: never)
  covered_radius_m: 0
  # ... turned less than this from it
  covered_rotation_rad: 0.35
  # ... once its robot has driven this far past it
  release_after_travel_m: 6
  # after a covered node the next comes this far from it ...
  covered_node_min_travel_m: 0.5
  # ... or turned this much
  covered_node_min_rotation_rad: 0.25
  # the submap holds the candidate's neighbours within this much driving on each side
  submap_half_travel_m: 3
  # scans in a submap at most
  submap_max_nodes: 21
  # search half-width right after a closure
  window_translation_m: 0.4
  # search half-angle right after a closure
  window_rotation_rad: 0.15
  # the half-width grows by this per metre driven since the last closure
  drift_translation_per_m: 0.04
  # the half-angle grows by this per metre driven since the last closure
  drift_rotation_rad_per_m: 0.004
  # ... the driving counted from the candidate through the pose graph instead (a closed loop a shortcut)
  window_from_graph: true
  # cap of the search half-width
  max_window_translation_m: 3
  # cap of the search half-angle
  max_window_rotation_rad: 0.35
  # a robot that failed to register this many scans since its last closure ...
  lost_min_failed_registrations: 2
  # ... may search up to this half-width (0: never beyond max_window_translation_m)
  lost_max_window_translation_m: 4.5
  # a registration also counts as failed there when more than this fraction of its returns contradict the map (0: failed ones only; needs the localizer's contradiction check, which runs with its guard) ...
  lost_min_contradiction_ratio: 0.5
  # ... while ICP matched less than this fraction of the scan
  lost_max_inlier_ratio: 0.35
  # a lost robot searches for loops from its scans that fail to register too (probe nodes, never in the map)
  probe_when_lost: true
  # a window wider than this many coarse steps is first searched at steps of this fraction of it (0: one level)
  wide_steps: 12
  # a match is accepted with at least this fraction of the scan matched ...
  min_inlier_ratio: 0.35
  # ... a point-to-line RMS of at most this ...
  max_rms_m: 0.035
  # ... and a correlative score (0..1) of at least this
  min_score: 0.15
  # ... and a translational sigma of at most this along its weakest direction (corridors slide)
  max_match_sigma_m: 0.004
  # ... and at most this fraction of either side's returns inside space the other saw free (0: off)
  max_free_space_conflict_ratio: 0.3
  # ... counting returns this far in front of the other's return on their bearing
  free_space_margin_m: 0.3
  # a wide window searches the submaps of this many candidates at most, nearest first
  wide_candidates: 4
  # ... each this far at least from those taken
  wide_candidate_spacing_m: 3
  # a closure that moves older nodes more than this has them search for loops again (0: off)
  retry_min_correction_m: 1
  # ... one every this much of their driving
  retry_spacing_m: 2
  # the search's prior towards the guess has this fraction of the window as sigma
  prior_window_fraction: 0.5
  # uncertainty of tracking's motion between two consecutive graph nodes
  odometry_sigma_translation_m: 0.05
  # ... its heading
  odometry_sigma_rotation_rad: 0.01
  # uncertainty of a loop match
  loop_sigma_translation_m: 0.05
  # ... its heading
  loop_sigma_rotation_rad: 0.01
  # wheel odometry edge between consecutive nodes: translation sigma per metre of the step (0: no such edges)
  wheel_sigma_translation_per_m: 0.12
  # wheel odometry edge: rotation sigma per metre of the step
  wheel_sigma_rotation_per_m: 0.02
  # wheel odometry edge: rotation sigma per radian turned
  wheel_sigma_rotation_per_rad: 0.005
  # wheel odometry edge: smallest translation sigma
  wheel_min_sigma_translation_m: 0.01
  # wheel odometry edge: smallest rotation sigma
  wheel_min_sigma_rotation_rad: 0.005
  # a match whose weakest direction has less than this fraction of its strongest's point information keeps only that fraction of the loop edge's information along it (corridors; 0: off)
  weak_direction_ratio: 0.05
  # the same for tracking's edges, from its registration (0: isotropic)
  tracking_weak_direction_ratio: 1
  # Cauchy kernel scale of loop edges in sigmas (0: plain least squares)
  loop_robust_scale: 3
  # rebuild the map when a correction moved some pose more than this ...
  rebuild_min_correction_m: 0.08
  # ... or turned it more than this
  rebuild_min_correction_rad: 0.02
  # ... counting only poses within this of a robot's current position (0: all)
  rebuild_radius_m: 12
  # a rebuild during the run integrates returns up to this range only (0: integration.max_range_m)
  rebuild_max_range_m: 6
  # ... and only scans taken within this of a robot (0: all); the map is rebuilt whole at the end
  rebuild_local_m: 12
  # ... at most once per this much driving of a robot (a rebuild integrates every scan again)
  rebuild_every_m: 0
  # ... and only the cells within this in front of each return (0: whole rays)
  rebuild_free_band_m: 0.2
  # a correction leaving every node near the robots within this of the grid is not applied to tracking (m)
  apply_min_correction_m: 0
  # ... and within this heading (rad)
  apply_min_correction_rad: 0

refinement:
  # after the last scan, match every pose against the poses near it and optimize the graph once more (needs loop_closure)
  enabled: true
  # a pose's partners lie within this of it ...
  radius_m: 3
  # ... at most this many, the nearest
  max_pairs_per_node: 16
  # ... skipping partners of one robot fewer than this many nodes from one taken (0: off)
  partner_spacing_nodes: 0
  # a partner's submap: its scan and this many of its robot's scans on each side
  submap_half_nodes: 2
  # scan points per match at most, evenly subsampled
  max_points: 90
  # a match is accepted with at least this fraction of the scan matched ...
  min_inlier_ratio: 0.5
  # ... and a point-to-line RMS of at most this
  max_rms_m: 0.03
  # uncertainty of a match edge
  sigma_translation_m: 0.1
  # ... its heading
  sigma_rotation_rad: 0.02
  # Cauchy kernel scale of match edges in sigmas (0: plain least squares)
  robust_scale: 3

occupancy:
  # cells with less weight stay unknown in the exported grid
  min_weight: 0

footprint:
  # beams ending this close in front of another robot count as hitting it
  margin_m: 0.15
  # half-size of each robot's square footprint
  robot_half_size_m: 0.3
