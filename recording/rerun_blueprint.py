"""The Rerun blueprint every aresim view ships with (live runs, ``aresim view``, ``replay --rerun``):
the vehicle close up (the camera follows it), the whole trajectory over the Earth, the events and
guidance phases, and one time-series panel per group of ``rerun_series`` (attitude, rates, gimbal,
bending, aero, trajectory, mass, flight modes), its title naming the series, colours and unit.
"""
from .rerun_series import GROUPS, visible

# the plots show this much sim time before the cursor: the last phase of flight at a readable
# scale, and a drawing cost that does not grow over the ascent
PLOT_WINDOW_S = 40.0
CLOSE_VIEW = "Vehicle, site frame X east Y north Z up [ft]; gimbal x10, bending x100"
TRAJECTORY_VIEW = "Trajectory and ground track [ft]"


def default_blueprint():
    import rerun as rr
    import rerun.blueprint as rrb
    window = rrb.VisibleTimeRange("sim_time", start=rrb.TimeRangeBoundary.cursor_relative(seconds=-PLOT_WINDOW_S),
                                  end=rrb.TimeRangeBoundary.cursor_relative())
    plots = [rrb.TimeSeriesView(name=title, origin="/series", plot_legend=rrb.PlotLegend(visible=False),
                                time_ranges=[window],
                                overrides={"/series": rr.SeriesLines.from_fields(visible_series=visible(group))})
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
