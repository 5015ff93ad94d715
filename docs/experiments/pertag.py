import json,glob,sys
for tag in sys.argv[1:]:
    rs={}
    for f in glob.glob(f"logs/{tag}.*.json"):
        try: r=json.load(open(f)); rs[r["seed"]]=r
        except Exception: pass
    print(f"{tag:12s}", " ".join(f"s{s}:{rs[s]['objok']*100:.1f}/{rs[s]['steps_ok']*100:.0f}" for s in sorted(rs)))
