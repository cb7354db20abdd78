<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="1"/></integrator>
    <sensor type="fisheye">
        <string name="lens" value='{"model": "equidistant", "image_size": [1024, 1024], "principal_point": [511.5, 511.5], "fov_deg": 185.0, "params": {"f": 304.45428698670514}}'/>
        <transform name="to_world"><matrix value="-0.99315893767485575 0.052049254398643517 -0.10452846326765347 0.050000000000000003 -0.04492692427853711 -0.99657853296041254 -0.069374340482214691 -0.029999999999999999 -0.10778170527238137 -0.064203603941032361 0.99209929001565178 0 0 0 0 1"/></transform>
        <sampler type="stratified"><integer name="sample_count" value="64"/></sampler>
        <film type="hdrfilm"><integer name="width" value="1024"/><integer name="height" value="1024"/><string name="pixel_format" value="rgb"/><rfilter type="tent"/></film>
    </sensor>
    <shape type="rectangle" id="wall_000_+x">
        <transform name="to_world"><matrix value="0 0 -1 6 0 5 0 0 8 0 0 2 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [6.0, 0.0, 2.0], "ea": [0.0, 0.0, 8.0], "eb": [0.0, 5.0, 0.0], "bg": 0.05, "layers": []}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_001_-x">
        <transform name="to_world"><matrix value="0 0 1 -6 5 0 0 0 0 8 0 2 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [-6.0, 0.0, 2.0], "ea": [0.0, 5.0, 0.0], "eb": [0.0, 0.0, 8.0], "bg": 0.05, "layers": []}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_002_+y">
        <transform name="to_world"><matrix value="6 0 0 0 0 0 -1 5 0 8 0 2 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, 5.0, 2.0], "ea": [6.0, 0.0, 0.0], "eb": [0.0, 0.0, 8.0], "bg": 0.05, "layers": []}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_003_-y">
        <transform name="to_world"><matrix value="0 6 0 0 0 0 1 -5 8 0 0 2 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, -5.0, 2.0], "ea": [0.0, 0.0, 8.0], "eb": [6.0, 0.0, 0.0], "bg": 0.05, "layers": []}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_004_+z">
        <transform name="to_world"><matrix value="0 6 0 0 5 0 0 0 0 0 -1 10 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, 0.0, 10.0], "ea": [0.0, 5.0, 0.0], "eb": [6.0, 0.0, 0.0], "bg": 0.05, "layers": []}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_005_-z">
        <transform name="to_world"><matrix value="6 0 0 0 0 5 0 0 0 0 1 -6 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, 0.0, -6.0], "ea": [6.0, 0.0, 0.0], "eb": [0.0, 5.0, 0.0], "bg": 0.05, "layers": []}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_006_board">
        <transform name="to_world"><matrix value="1.2854131282102763 -0.10143430509261273 0.34025608538439722 0 -0.13106096848635268 -0.99484223962916796 -0.034692575565915013 0 0.47027769707279449 0 -0.93969262078590843 3 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.0, 0.0, 3.0], "ea": [1.2854131282102763, -0.13106096848635268, 0.4702776970727945], "eb": [-0.10143430509261273, -0.994842239629168, 0.0], "bg": 0.85, "layers": [{"kind": "checker", "n": [9, 6], "box": [-0.8181818181818182, 0.8181818181818182, -0.75, 0.75], "lo": 0.08, "hi": 0.85}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_007_board">
        <transform name="to_world"><matrix value="1.1345175601653068 0.25263500554207141 0.50535083954300708 -2.2587803955124763 0.34308709501630441 -0.96544220086147392 0.075247463218308872 -0.48621489746740487 0.69698360878132049 0.064007114999124662 -0.85962686571115687 1.5816150600981456 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [-2.2587803955124763, -0.48621489746740487, 1.5816150600981456], "ea": [1.1345175601653068, 0.3430870950163044, 0.6969836087813205], "eb": [0.2526350055420714, -0.9654422008614739, 0.06400711499912466], "bg": 0.85, "layers": [{"kind": "checker", "n": [9, 6], "box": [-0.8181818181818182, 0.8181818181818182, -0.75, 0.75], "lo": 0.08, "hi": 0.85}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_008_board">
        <transform name="to_world"><matrix value="1.2135629674392698 0.11299044237375958 -0.45636153106752392 2.6768521719609852 -0.066029180778995486 -0.94394763779256752 -0.32658355639331976 0.82822094432806637 -0.64306303839176504 0.31015482752653373 -0.82769398551348483 1.5454813220625097 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [2.6768521719609852, 0.8282209443280664, 1.5454813220625097], "ea": [1.2135629674392698, -0.06602918077899549, -0.643063038391765], "eb": [0.11299044237375958, -0.9439476377925675, 0.3101548275265337], "bg": 0.85, "layers": [{"kind": "checker", "n": [9, 6], "box": [-0.8181818181818182, 0.8181818181818182, -0.75, 0.75], "lo": 0.08, "hi": 0.85}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_009_board">
        <transform name="to_world"><matrix value="1.1287151105524047 -0.54764961622275821 0.16195623297827275 0.14565884203317755 -0.2423420760360982 -0.5126827122269052 -0.84029328405364223 1.9917155521093428 0.74692537605385112 0.66123848529462514 -0.51737546846930449 1.664888182798872 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [0.14565884203317755, 1.9917155521093428, 1.664888182798872], "ea": [1.1287151105524047, -0.2423420760360982, 0.7469253760538511], "eb": [-0.5476496162227582, -0.5126827122269052, 0.6612384852946251], "bg": 0.85, "layers": [{"kind": "checker", "n": [9, 6], "box": [-0.8181818181818182, 0.8181818181818182, -0.75, 0.75], "lo": 0.08, "hi": 0.85}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_010_board">
        <transform name="to_world"><matrix value="0.99247399339745546 0.68999663385228061 -0.053948698731725482 -0.52967167641633006 0.73453075428285719 -0.50587106311863661 0.67728897547450395 -2.211710519580278 0.60504953800690098 -0.51768630730563281 -0.73373645241724927 1.4552609706785422 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [-0.5296716764163301, -2.211710519580278, 1.4552609706785422], "ea": [0.9924739933974555, 0.7345307542828572, 0.605049538006901], "eb": [0.6899966338522806, -0.5058710631186366, -0.5176863073056328], "bg": 0.85, "layers": [{"kind": "checker", "n": [9, 6], "box": [-0.8181818181818182, 0.8181818181818182, -0.75, 0.75], "lo": 0.08, "hi": 0.85}]}'/></texture>
        </emitter>
    </shape>
    <shape type="rectangle" id="wall_011_board">
        <transform name="to_world"><matrix value="0.87906374023559264 -0.42331238663894605 -0.64193280987757406 2.2313473382225748 -0.37741453799670399 -0.90546129819857391 0.3237263586539641 -1.0565456543517486 -0.98763870272065835 -0.030764602753696028 -0.69507086855609712 0.39344673906065675 0 0 0 1"/></transform>
        <emitter type="area">
            <texture type="linepattern" name="radiance"><string name="spec" value='{"c": [2.231347338222575, -1.0565456543517486, 0.39344673906065675], "ea": [0.8790637402355926, -0.377414537996704, -0.9876387027206583], "eb": [-0.42331238663894605, -0.9054612981985739, -0.030764602753696028], "bg": 0.85, "layers": [{"kind": "checker", "n": [9, 6], "box": [-0.8181818181818182, 0.8181818181818182, -0.75, 0.75], "lo": 0.08, "hi": 0.85}]}'/></texture>
        </emitter>
    </shape>
</scene>
