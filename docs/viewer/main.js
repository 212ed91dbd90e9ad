// The app root of Foxglove Studio 1.48 (studio-base's `App`, as its web build mounts it) with an
// in-memory configuration and a layout store holding one layout, "aerobot": a 3D panel on the
// display frame `world` with the URDF from /robot_description, /tf and the /scene markers.
// The page URL picks the recording and the time, Foxglove's own deep-link parameters:
//   index.html?ds=remote-file&ds.url=URL_OF.mcap&layoutId=aerobot&time=RFC3339
// Optional: &cam=distance,phi,thetaOffset,targetX,targetY,targetZ (metres, degrees: phi from
// straight down, thetaOffset about z), &labels=1 (frame names).
(async () => {
  const sb = window; // the UMD bundle puts studio-base's exports on the global object
  const e = React.createElement;
  const q = new URLSearchParams(location.search);
  const [distance, phi, thetaOffset, tx, ty, tz] = (q.get("cam") ?? "3.2,72,25,0,0,0.6").split(",").map(Number);

  class MemoryConfiguration {
    constructor() { this.values = new Map(); this.listeners = new Map(); }
    get(key) { return this.values.get(key); }
    async set(key, value) {
      this.values.set(key, value);
      for (const cb of this.listeners.get(key) ?? []) cb(value);
    }
    addChangeListener(key, cb) {
      if (!this.listeners.has(key)) this.listeners.set(key, new Set());
      this.listeners.get(key).add(cb);
    }
    removeChangeListener(key, cb) { this.listeners.get(key)?.delete(cb); }
  }

  const panel = "3D!aerobot";
  const layoutData = {
    configById: {
      [panel]: {
        cameraState: {
          distance, perspective: true, phi, thetaOffset,
          targetOffset: [tx, ty, tz], target: [0, 0, 0], targetOrientation: [0, 0, 0, 1],
          fovy: 45, near: 0.01, far: 5000,
        },
        followMode: "follow-none",
        followTf: "world",
        scene: { transforms: { showLabel: q.get("labels") === "1", labelSize: 0.04, axisScale: 0.6 } },
        transforms: {},
        topics: {
          "/robot_description": { visible: true },
          "/scene": { visible: true },
        },
        layers: {
          grid: {
            visible: true, frameLocked: true, label: "Grid", instanceId: "grid",
            layerId: "foxglove.Grid", size: 4, divisions: 20, lineWidth: 1, color: "#248eff80",
            position: [0, 0, 0], rotation: [0, 0, 0], order: 1,
          },
        },
        publish: { type: "point", poseTopic: "/move_base_simple/goal", pointTopic: "/clicked_point",
                   poseEstimateTopic: "/initialpose", poseEstimateXDeviation: 0.5,
                   poseEstimateYDeviation: 0.5, poseEstimateThetaDeviation: 0.26179939 },
      },
    },
    globalVariables: {},
    userNodes: {},
    playbackConfig: { speed: 1 },
    layout: panel,
  };
  const layouts = new Map([["aerobot", {
    id: "aerobot", name: "Aerobot 3D", permission: "CREATOR_WRITE",
    baseline: { data: layoutData, savedAt: undefined }, working: undefined, syncInfo: undefined,
  }]]);
  const layoutStorage = {
    async list() { return [...layouts.values()]; },
    async get(_ns, id) { return layouts.get(id); },
    async put(_ns, layout) { layouts.set(layout.id, layout); return layout; },
    async delete(_ns, id) { layouts.delete(id); },
    async importLayouts() {},
    async migrateUnnamespacedLayouts() {},
  };

  // The 3D panel's one-time "open settings" tooltip counts as shown (studio-base keeps the user
  // profile in localStorage).
  const profileKey = "studio.profile-data";
  const profile = JSON.parse(localStorage.getItem(profileKey) || "{}");
  profile.onboarding = { settingsTooltipShownForPanelTypes: ["3D"] };
  localStorage.setItem(profileKey, JSON.stringify(profile));

  await sb.initI18n();
  const dataSources = [
    new sb.RemoteDataSourceFactory(),
    new sb.McapLocalDataSourceFactory(),
    new sb.FoxgloveWebSocketDataSourceFactory(),
  ];
  ReactDOM.render(
    e(sb.App, {
      deepLinks: [location.href],
      dataSources,
      appConfiguration: new MemoryConfiguration(),
      layoutStorage,
      extensionLoaders: [],
      enableGlobalCss: true,
    }),
    document.getElementById("root"),
  );
})().catch((err) => {
  console.error(err);
  document.body.textContent = "viewer failed: " + err;
});
