<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="1"/></integrator>
    <sensor type="fisheye">
        <string name="lens" value='{"model": "equidistant", "image_size": [1024, 1024], "principal_point": [511.5, 511.5], "fov_deg": 185.0, "params": {"f": 304.45428698670514}}'/>
        <transform name="to_world"><matrix value="-0.90359258664442377 0.17564060632649375 -0.39073112848927377 0.90000000000000002 -0.070331710792731678 -0.96053252067854034 -0.26912957320944297 -0.59999999999999998 -0.42258003717426984 -0.21570269847220508 0.88028316924362571 -1.3 0 0 0 1"/></transform>
        <sampler type="stratified"><integer name="sample_count" value="64"/></sampler>
        <film type="hdrfilm"><integer name="width" value="1024"/><integer name="height" value="1024"/><string name="pixel_format" value="rgb"/><rfilter type="tent"/></film>
    </sensor>
    <shape type="rectangle" id="wall_000_+x">
        <transform name="to_world"><matrix value="0 0 -1 5 0 4 0 0 6 0 0 0 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [5.0, 0.0, 0.0], "ea": [0.0, 0.0, 6.0], "eb": [0.0, 4.0, 0.0], "bg": 0.15, "layers": [{"kind": "glines", "axis": "s", "start": -0.7777777777777778, "step": 0.16666666666666674, "count": 11, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.9, -0.6, -1.3]}, {"kind": "glines", "axis": "t", "start": -0.6666666666666666, "step": 0.24999999999999994, "count": 7, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.9, -0.6, -1.3]}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_001_-x">
        <transform name="to_world"><matrix value="0 0 1 -5 4 0 0 0 0 6 0 0 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [-5.0, 0.0, 0.0], "ea": [0.0, 4.0, 0.0], "eb": [0.0, 0.0, 6.0], "bg": 0.15, "layers": [{"kind": "glines", "axis": "s", "start": -0.6666666666666666, "step": 0.24999999999999994, "count": 7, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.9, -0.6, -1.3]}, {"kind": "glines", "axis": "t", "start": -0.7777777777777778, "step": 0.16666666666666674, "count": 11, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.9, -0.6, -1.3]}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_002_+y">
        <transform name="to_world"><matrix value="5 0 0 0 0 0 -1 4 0 6 0 0 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, 4.0, 0.0], "ea": [5.0, 0.0, 0.0], "eb": [0.0, 0.0, 6.0], "bg": 0.15, "layers": [{"kind": "glines", "axis": "s", "start": -0.7333333333333333, "step": 0.19999999999999996, "count": 9, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.9, -0.6, -1.3]}, {"kind": "glines", "axis": "t", "start": -0.7777777777777778, "step": 0.16666666666666674, "count": 11, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.9, -0.6, -1.3]}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_003_-y">
        <transform name="to_world"><matrix value="0 5 0 0 0 0 1 -4 6 0 0 0 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, -4.0, 0.0], "ea": [0.0, 0.0, 6.0], "eb": [5.0, 0.0, 0.0], "bg": 0.15, "layers": [{"kind": "glines", "axis": "s", "start": -0.7777777777777778, "step": 0.16666666666666674, "count": 11, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.9, -0.6, -1.3]}, {"kind": "glines", "axis": "t", "start": -0.7333333333333333, "step": 0.19999999999999996, "count": 9, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.9, -0.6, -1.3]}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_004_+z">
        <transform name="to_world"><matrix value="0 5 0 0 4 0 0 0 0 0 -1 6 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, 0.0, 6.0], "ea": [0.0, 4.0, 0.0], "eb": [5.0, 0.0, 0.0], "bg": 0.15, "layers": [{"kind": "glines", "axis": "s", "start": -0.6666666666666666, "step": 0.24999999999999994, "count": 7, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.9, -0.6, -1.3]}, {"kind": "glines", "axis": "t", "start": -0.7333333333333333, "step": 0.19999999999999996, "count": 9, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.9, -0.6, -1.3]}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_005_-z">
        <transform name="to_world"><matrix value="5 0 0 0 0 4 0 0 0 0 1 -6 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, 0.0, -6.0], "ea": [5.0, 0.0, 0.0], "eb": [0.0, 4.0, 0.0], "bg": 0.15, "layers": [{"kind": "glines", "axis": "s", "start": -0.7333333333333333, "step": 0.19999999999999996, "count": 9, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.9, -0.6, -1.3]}, {"kind": "glines", "axis": "t", "start": -0.6666666666666666, "step": 0.24999999999999994, "count": 7, "value": 0.9, "angle": 0.0065691306888618186, "eye": [0.9, -0.6, -1.3]}]}'/></texture>
        </emitter>
    </shape>
</scene>
