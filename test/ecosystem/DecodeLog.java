// DecodeLog LOG JAR: reads an LCM log with Java's lcm.logging.Log and decodes every event whose
// fingerprint is one of the jar's LCM types (each generated class: static LCM_FINGERPRINT and a
// byte[] constructor that checks it). Prints "CHANNEL TYPE COUNT" per channel, "undecodable CHANNEL
// COUNT" for events of no type in the jar, and for the 101st pmilc_state_t "state100 trial k x_r1".
import java.io.File;
import java.lang.reflect.Constructor;
import java.util.Enumeration;
import java.util.HashMap;
import java.util.Map;
import java.util.TreeMap;
import java.util.jar.JarEntry;
import java.util.jar.JarFile;

public class DecodeLog {
  public static void main(String[] args) throws Exception {
    Map<Long, Class<?>> byFingerprint = new HashMap<>();
    try (JarFile jar = new JarFile(args[1])) {
      for (Enumeration<JarEntry> e = jar.entries(); e.hasMoreElements();) {
        String n = e.nextElement().getName();
        if (!n.endsWith(".class") || n.contains("$")) continue;
        Class<?> c = Class.forName(n.replace('/', '.').replace(".class", ""));
        byFingerprint.put(c.getField("LCM_FINGERPRINT").getLong(null), c);
      }
    }
    Map<String, Integer> counts = new TreeMap<>();
    Map<String, String> types = new TreeMap<>();
    Map<String, Integer> undecodable = new TreeMap<>();
    int states = 0;
    lcm.logging.Log log = new lcm.logging.Log(args[0], "r");
    while (true) {
      lcm.logging.Log.Event ev;
      try {
        ev = log.readNext();
      } catch (java.io.EOFException eof) {
        break;
      }
      long fp = ev.data.length >= 8 ? new java.io.DataInputStream(new java.io.ByteArrayInputStream(ev.data)).readLong() : 0;
      Class<?> c = byFingerprint.get(fp);
      if (c == null) {
        undecodable.merge(ev.channel, 1, Integer::sum);
        continue;
      }
      Constructor<?> ctor = c.getConstructor(byte[].class);
      Object m = ctor.newInstance((Object) ev.data);  // throws on a bad fingerprint or a short buffer
      counts.merge(ev.channel, 1, Integer::sum);
      types.put(ev.channel, c.getName());
      if (c.getSimpleName().equals("pmilc_state_t") && states++ == 100)
        System.out.println("state100 " + c.getField("trial").getLong(m) + " " + c.getField("k").getInt(m) + " "
                           + Double.toString(c.getField("x_r1").getDouble(m)));
    }
    for (Map.Entry<String, Integer> e : counts.entrySet())
      System.out.println(e.getKey() + " " + types.get(e.getKey()) + " " + e.getValue());
    for (Map.Entry<String, Integer> e : undecodable.entrySet())
      System.out.println("undecodable " + e.getKey() + " " + e.getValue());
  }
}
