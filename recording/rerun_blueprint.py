"""The Rerun blueprint every aresim view ships with (live runs, ``aresim view``, ``replay --rerun``):
the vehicle close up (the camera follows it), the whole trajectory over the Earth, the events and
guidance phases and faults, and one time-series panel per group of ``rerun_series`` (attitude,
rates, gimbal, bending, aero, trajectory, mass, flight modes), its title naming the series and unit,
its legend right of the time cursor.
"""
from .rerun_series import ENTITY, GROUPS, legend_names, visible

# the plots show this much sim time before the cursor: the last phase of flight at a readable
# scale, and a drawing cost that does not grow over the ascent
PLOT_WINDOW_S = 40.0
CLOSE_VIEW = "Vehicle, site frame X east Y north Z up [ft]; gimbal x10, bending x100"
TRAJECTORY_VIEW = "Trajectory and ground track [ft]"
# Rerun's legend can only sit inside a plot, in a corner: each panel's time axis runs on past the
# cursor, where no data can be yet, far enough for its legend (the right-hand corner) to cover
# none. Sized for the plot area of a panel in a 1280 px wide window (wider windows leave more room).
PANEL_PX = 350.0
LEGEND_PX_PER_CHAR, LEGEND_PX_PAD = 6.2, 34.0


def legend_room_s(group):
    """Seconds of time axis past the cursor that a group's legend needs."""
    w = LEGEND_PX_PAD + LEGEND_PX_PER_CHAR * max(len(name) for name in legend_names(group))
    return PLOT_WINDOW_S * w / (PANEL_PX - w)


def default_blueprint():
    import rerun as rr
    import rerun.blueprint as rrb
    from rerun.blueprint.components import Corner2D
    start = rrb.TimeRangeBoundary.cursor_relative(seconds=-PLOT_WINDOW_S)
    window = rrb.VisibleTimeRange("sim_time", start=start, end=rrb.TimeRangeBoundary.cursor_relative())
    plots = [rrb.TimeSeriesView(
        name=title, origin=ENTITY, contents=[ENTITY], time_ranges=[window],
        plot_legend=rrb.PlotLegend(corner=Corner2D.RightTop, visible=True),
        axis_x=rrb.TimeAxis(view_range=rr.TimeRange(
            start=start, end=rrb.TimeRangeBoundary.cursor_relative(seconds=legend_room_s(group)))),
        overrides={ENTITY: rr.SeriesLines.from_fields(visible_series=visible(group), names=legend_names(group))})
        for group, title in GROUPS]
    close = rrb.Spatial3DView(
        origin="/world", name=CLOSE_VIEW, contents=["/world/**", "- /world/trajectory", "- /world/earth"],
        line_grid=rrb.LineGrid3D(visible=False),
        eye_controls=rrb.EyeControls3D(position=(-300.0, -380.0, -110.0), look_target=(0.0, 0.0, -90.0),
                                       eye_up=(0.0, 0.0, 1.0), tracking_entity="/world/vehicle/body"))
    whole = rrb.Spatial3DView(
        origin="/world", name=TRAJECTORY_VIEW, contents=["/world/trajectory", "/world/earth"],
        line_grid=rrb.LineGrid3D(visible=False),  # the Earth is the ground; the grid costs a software renderer
        eye_controls=rrb.EyeControls3D(position=(-60_000.0, -150_000.0, 60_000.0),
                                       look_target=(50_000.0, 50_000.0, 50_000.0), eye_up=(0.0, 0.0, 1.0)))
    from rerun.blueprint.encodings import TextLogColumn
    text_only = rrb.TextLogColumns(text_log_columns=[TextLogColumn(kind="Body", visible=True),
                                                     TextLogColumn(kind="EntityPath", visible=False),
                                                     TextLogColumn(kind="LogLevel", visible=False)])
    log = rrb.TextLogView(origin="/", contents=["/events/**", "/phases/**", "/faults/**"],
                          name="Events, guidance phases, faults", columns=text_only)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(close, rrb.Horizontal(whole, log, column_shares=[1, 1]), row_shares=[3, 2]),
            rrb.Grid(*plots, grid_columns=2),
            column_shares=[2, 3]),
        rrb.TimePanel(state="collapsed", timeline="sim_time"),
        collapse_panels=True,
    )
